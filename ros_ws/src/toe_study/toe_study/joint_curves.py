"""The study's joint-angle curves over stance, and how well a model curve fits them.

The published curves (``Hip/Hip_angle_<k>.xlsx``, ``Knee/``, ``Ankle/``, ``Toe/Toe_angle_<k>``)
hold 101 samples of one gait cycle from heel strike, one column per subject (``SUB1``..). Each
subject's curve is cut at that subject's own stance fraction in the same condition (stance /
(stance + swing), ``02. Time_data_summary.xlsx``) and resampled to 0..100 % of stance; a
group's curve is the mean of its subjects' stance curves.

Signs (Visual3D, as published): hip > 0 flexion, knee < 0 flexion, ankle > 0 dorsiflexion,
toe > 0 dorsiflexion, as the walker's. The published ankle angle has its zero far from a
neutral foot (about +62 deg at heel strike), so the ankle is scored by its *shape*: both
curves minus their stance mean. Every joint gets both figures (absolute and shape).
The 0 Nm/deg toe curve is published on another time base (only until the toe joint leaves the
ground) and is not used; the locked toe has no toe curve.
"""
from __future__ import annotations

import math
import os
import re

import numpy as np
import pandas as pd

from .conditions import CONDITIONS, canonical
from .study_data import StudyData, StudyDataError

JOINTS = ('hip', 'knee', 'ankle', 'toe')
SHAPE_ONLY = ('ankle',)          # scored with the stance-mean offset removed (see above)
STANCE_SAMPLES = 51
GOOD_R2 = 0.6                     # the model-study issue's target for hip, knee and ankle
_FORMULA = re.compile(r'^=\s*([-+]?[0-9.]+(?:[eE][-+]?\d+)?)\s*([-+])\s*'
                      r'([-+]?[0-9.]+(?:[eE][-+]?\d+)?)\s*$')


def _condition_from_code(code: str) -> str:
    """'0', '056', '0.98', '14', 'inf' -> the canonical label (file names drop the dot)."""
    try:
        return canonical(code)
    except ValueError:
        if code.isdigit() and len(code) > 1:
            return canonical(code[0] + '.' + code[1:])
        raise


def _number(v) -> float:
    """A cell as a float; a simple published formula such as '=38.97--7.01' is evaluated."""
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return float(v)
    if isinstance(v, str):
        m = _FORMULA.match(v.strip())
        if m:
            a, op, b = float(m.group(1)), m.group(2), float(m.group(3))
            return a + b if op == '+' else a - b
        try:
            return float(v)
        except ValueError:
            return math.nan
    return math.nan


def load_angle_curves(data_dir: str) -> dict[tuple[str, str], pd.DataFrame]:
    """(joint, condition) -> DataFrame, 101 rows (0..100 % gait cycle) x subject columns
    (ints). Conditions without a usable 101-sample file are absent."""
    out = {}
    for joint in JOINTS:
        folder = os.path.join(data_dir, joint.capitalize())
        if not os.path.isdir(folder):
            continue
        prefix = f'{joint.capitalize()}_angle_'
        for name in sorted(os.listdir(folder)):
            stem, ext = os.path.splitext(name)
            if ext != '.xlsx' or not stem.startswith(prefix):
                continue
            try:
                cond = _condition_from_code(stem[len(prefix):])
                raw = pd.read_excel(os.path.join(folder, name), header=0)
            except (ValueError, OSError) as exc:
                raise StudyDataError(f'{name}: {exc}') from exc
            cols = {c: int(str(c)[3:]) for c in raw.columns
                    if re.fullmatch(r'SUB\d+', str(c).strip().upper())}
            if not cols:
                raise StudyDataError(f'{name}: no SUB<n> columns')
            df = raw[list(cols)].apply(lambda col: col.map(_number)).rename(columns=cols)
            if len(df) != 101 or df.isna().all(axis=1).any():
                continue                    # another time base (the 0 Nm/deg toe curve)
            out[(joint, cond)] = df.reset_index(drop=True)
    return out


def stance_fractions(study: StudyData) -> pd.Series:
    """(subject, condition) -> stance fraction of the gait cycle."""
    s = study.spatiotemporal
    frac = s.stance_time_s / (s.stance_time_s + s.swing_time_s)
    return pd.Series(frac.to_numpy(), index=pd.MultiIndex.from_arrays([s.subject, s.condition]))


def stance_curve(cycle: np.ndarray, stance_fraction: float,
                 samples: int = STANCE_SAMPLES) -> np.ndarray:
    """A 0..100 % gait-cycle curve (any length) cut at ``stance_fraction`` and resampled to
    ``samples`` points over stance."""
    y = np.asarray(cycle, float)
    x = np.linspace(0.0, 1.0, len(y))
    return np.interp(np.linspace(0.0, stance_fraction, samples), x, y)


def group_stance_curves(curves: dict, study: StudyData, subjects=None,
                        samples: int = STANCE_SAMPLES) -> dict[tuple[str, str], np.ndarray]:
    """(joint, condition) -> mean stance curve [deg] over ``subjects`` (default: all)."""
    frac = stance_fractions(study)
    out = {}
    for (joint, cond), df in curves.items():
        subs = [s for s in (subjects if subjects is not None else df.columns) if s in df.columns]
        rows = [stance_curve(df[s].to_numpy(), float(frac[(s, cond)]), samples)
                for s in subs if (s, cond) in frac.index and np.isfinite(df[s]).all()]
        if rows:
            out[(joint, cond)] = np.mean(rows, axis=0)
    return out


def fit(model, study) -> dict:
    """R^2 (1 - SS_res / SS_tot about the study curve's mean) and RMS error [deg] of a model
    curve against a study curve of the same length, absolute and with each curve's mean
    removed (``r2_shape``, ``rms_shape_deg``)."""
    m, s = np.asarray(model, float), np.asarray(study, float)
    if m.shape != s.shape:
        m = np.interp(np.linspace(0, 1, len(s)), np.linspace(0, 1, len(m)), m)
    tot = float(np.sum((s - s.mean()) ** 2))
    res = float(np.sum((m - s) ** 2))
    res_shape = float(np.sum(((m - m.mean()) - (s - s.mean())) ** 2))
    n = len(s)
    return {'r2': 1.0 - res / tot if tot > 0 else math.nan,
            'rms_deg': math.sqrt(res / n),
            'r2_shape': 1.0 - res_shape / tot if tot > 0 else math.nan,
            'rms_shape_deg': math.sqrt(res_shape / n)}


def curve_scores(points: list[dict], study: StudyData, curves: dict,
                 groups: dict) -> list[dict]:
    """Per joint and group: the fit of each condition's model stance curve
    (``point['stance_curves_deg'][joint]``) to the group's mean curve, and the scored R^2
    (shape for SHAPE_ONLY joints, absolute otherwise) averaged over the conditions.
    ``curves``: :func:`load_angle_curves` (read once, scored for every variant)."""
    by = {canonical(p['condition']): p for p in points}
    rows = []
    for g, label in groups.items():
        subs = None if label is None else \
            list(study.subjects.subject[study.subjects.group == label])
        means = group_stance_curves(curves, study, subs)
        for joint in JOINTS:
            per = {}
            for c in CONDITIONS:
                mc = (by.get(c) or {}).get('stance_curves_deg') or {}
                if (joint, c) in means and mc.get(joint) is not None:
                    per[c] = fit(mc[joint], means[(joint, c)])
            key = 'r2_shape' if joint in SHAPE_ONLY else 'r2'
            vals = [f[key] for f in per.values() if math.isfinite(f[key])]
            rows.append({'joint': joint, 'group': g, 'scored': key,
                         'per_condition': per,
                         'mean_r2': float(np.mean(vals)) if vals else None,
                         'meets_target': bool(vals) and float(np.mean(vals)) >= GOOD_R2})
    return rows


def study_curve_table(study: StudyData, curves: dict, subjects=None) -> dict:
    """joint -> condition -> mean stance curve (list of deg), for reports and figures;
    ``curves``: :func:`load_angle_curves`."""
    means = group_stance_curves(curves, study, subjects)
    out: dict = {}
    for (joint, cond), y in means.items():
        out.setdefault(joint, {})[cond] = [float(v) for v in y]
    return out
