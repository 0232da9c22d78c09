"""Model predictions for the five tested springs against the study's measurements.

The model (a planar walker with a passive toe spring) is too simple to predict absolute gait
figures, so what is compared is the *trend across the conditions*: Spearman's rho between the
stiffness order (0 < 0.56 < 0.98 < 1.4 < inf Nm/deg) and a quantity, for the model and for
the study's group means (Total and the two median-height groups). ``agree`` is True when both
rho are defined, have the same sign and are both at least ``AGREE_RHO`` (0.5) in size
(:func:`trend_agrees`, the model study's rule too). A quantity the model does not change
across the conditions has an undefined rho and never agrees.

Model points are plain dicts keyed by ``k_nm_per_deg`` (a number or ``'inf'``), as written by
``toe_opt``'s spring curve; this module does not import toe_opt.
"""
from __future__ import annotations

import math
import os

import numpy as np
import pandas as pd
from scipy import stats

from .conditions import CONDITIONS, canonical
from .study_data import GROUP_SHORT, GROUP_TALL, StudyData, StudyDataError

GROUPS = {'Total': None, 'Group 1': GROUP_TALL, 'Group 2': GROUP_SHORT}
TOE_DIR = 'Toe'

#: model key -> (study column or recipe, unit)
QUANTITIES = {
    'heel_off_pct_gait_cycle': '% gait cycle',
    'stance_pct_gait_cycle': '% gait cycle',
    'stance_time_s': 's',
    'step_length_m': 'm',
    'speed_m_s': 'm/s',
}


def condition_label(k_nm_per_deg) -> str:
    return canonical('inf' if k_nm_per_deg == 'inf' or (isinstance(k_nm_per_deg, float)
                                                         and math.isinf(k_nm_per_deg))
                     else str(k_nm_per_deg))


def _study_values(study: StudyData) -> pd.DataFrame:
    """Per subject and condition, the compared quantities in the model's names and units."""
    s = study.spatiotemporal
    return pd.DataFrame({
        'subject': s.subject, 'condition': s.condition, 'group': s.group,
        'heel_off_pct_gait_cycle': 100.0 * s.heel_off_fraction,
        'stance_pct_gait_cycle': 100.0 * s.stance_time_s / (s.stance_time_s + s.swing_time_s),
        'stance_time_s': s.stance_time_s,
        'step_length_m': s.step_length_m,
        'speed_m_s': s.speed_m_s,
    })


def group_means(study: StudyData) -> dict[str, dict[str, list[float]]]:
    """group -> quantity -> mean per condition (in CONDITIONS order)."""
    v = _study_values(study)
    out = {}
    for name, g in GROUPS.items():
        d = v if g is None else v[v.group == g]
        m = d.groupby('condition')[list(QUANTITIES)].mean().reindex(list(CONDITIONS))
        out[name] = {q: [float(x) for x in m[q]] for q in QUANTITIES}
    return out


def trend_rho(values) -> float:
    """Spearman rho of values against the condition order; NaN if undefined (constant, or
    fewer than 3 finite values)."""
    y = np.asarray([np.nan if v is None else v for v in values], float)
    x = np.arange(len(y), dtype=float)
    ok = np.isfinite(y)
    if ok.sum() < 3 or np.ptp(y[ok]) <= 1e-9 * max(1.0, float(np.max(np.abs(y[ok])))):
        return math.nan
    return float(stats.spearmanr(x[ok], y[ok]).statistic)


def _agree(a: float, b: float) -> bool:
    return math.isfinite(a) and math.isfinite(b) and a != 0 and b != 0 and \
        math.copysign(1, a) == math.copysign(1, b)


def toe_angle_peaks(data_dir: str) -> dict[str, float]:
    """Mean over subjects of the per-subject peak toe angle [deg] per condition, from the
    study's ``Toe/Toe_angle_<k>.xlsx`` curves (conditions without a file are absent: the
    locked toe has no angle)."""
    out = {}
    folder = os.path.join(data_dir, TOE_DIR)
    if not os.path.isdir(folder):
        return out
    for name in sorted(os.listdir(folder)):
        stem, ext = os.path.splitext(name)
        if ext != '.xlsx' or not stem.startswith('Toe_angle_'):
            continue
        try:
            cond = canonical(stem[len('Toe_angle_'):])
            df = pd.read_excel(os.path.join(folder, name))
        except (ValueError, OSError) as exc:
            raise StudyDataError(f'{name}: {exc}') from exc
        subj = df[[c for c in df.columns if str(c).upper().startswith('SUB')]]
        subj = subj.apply(pd.to_numeric, errors='coerce')
        peaks = subj.max()
        if peaks.notna().sum() == 0:
            raise StudyDataError(f'{name}: no numeric SUB columns')
        out[cond] = float(peaks.mean())
    return out


def compare(points: list[dict], study: StudyData, data_dir: str | None = None) -> list[dict]:
    """Rows (quantity, group, model_rho, experiment_rho, agree, model values, experiment
    values, note) for the five tested conditions. ``points``: model points with
    ``k_nm_per_deg`` and the QUANTITIES keys (plus ``peak_toe_angle_deg`` /
    ``peak_toe_torque_nm``)."""
    by_cond = {}
    for p in points:
        try:
            by_cond[condition_label(p['k_nm_per_deg'])] = p
        except ValueError:
            continue
    missing = [c for c in CONDITIONS if c not in by_cond]
    if missing:
        raise ValueError(f'model points missing for conditions {missing}')
    model = {q: [by_cond[c].get(q) for c in CONDITIONS] for q in QUANTITIES}
    means = group_means(study)
    bounds = [set(by_cond[c].get('active_bounds') or []) for c in CONDITIONS
              if by_cond[c].get('cost') is not None]
    pinned = sorted(set.intersection(*bounds)) if bounds else []
    constant = 'model constant across the conditions' + (
        f'; bounds active at every condition: {", ".join(pinned)}' if pinned else '')
    rows = []
    for q in QUANTITIES:
        mr = trend_rho(model[q])
        for g in GROUPS:
            er = trend_rho(means[g][q])
            rows.append({'quantity': q, 'unit': QUANTITIES[q], 'group': g,
                         'model_rho': None if math.isnan(mr) else mr,
                         'experiment_rho': None if math.isnan(er) else er,
                         'agree': trend_agrees(mr, er), 'conditions': list(CONDITIONS),
                         'model': model[q], 'experiment': means[g][q],
                         'note': constant if math.isnan(mr) else ''})
    if data_dir:
        peaks = toe_angle_peaks(data_dir)
        conds = [c for c in CONDITIONS if c in peaks]
        mv = [by_cond[c].get('peak_toe_angle_deg') for c in conds]
        mr, er = trend_rho(mv), trend_rho([peaks[c] for c in conds])
        rows.append({'quantity': 'peak_toe_angle_deg', 'unit': 'deg', 'group': 'Total',
                     'model_rho': None if math.isnan(mr) else mr,
                     'experiment_rho': None if math.isnan(er) else er,
                     'agree': trend_agrees(mr, er), 'conditions': conds, 'model': mv,
                     'experiment': [peaks[c] for c in conds],
                     'note': 'ranking only: absolute toe angles are beyond the model; the '
                     'locked toe has no measured angle'})
        rows.append({'quantity': 'peak_toe_torque_nm', 'unit': 'N m', 'group': 'Total',
                     'model_rho': None if math.isnan(r := trend_rho(
                         [by_cond[c].get('peak_toe_torque_nm') for c in CONDITIONS])) else r,
                     'experiment_rho': None, 'agree': False, 'conditions': list(CONDITIONS),
                     'model': [by_cond[c].get('peak_toe_torque_nm') for c in CONDITIONS],
                     'experiment': None,
                     'note': 'the published data has toe angle curves only (no toe moment)'})
    return rows


def preference_agreement(recommended: dict[int, str], preference: pd.DataFrame) -> dict:
    """Hit rate of a recommended condition per subject against the subject's highest-rated
    condition(s), and the rate a uniform random pick of the five conditions would get
    (a subject with t tied top scores is hit by chance with probability t / 5).

    ``preference``: long table (subject, condition, score) as study_data loads it.
    """
    rows, hits, chance = [], 0, 0.0
    for subj, cond in sorted(recommended.items()):
        d = preference[preference.subject == subj]
        if d.empty:
            raise ValueError(f'subject {subj} has no preference scores')
        top = d.score.max()
        best = sorted(d[d.score == top].condition, key=CONDITIONS.index)
        hit = canonical(cond) in best
        hits += hit
        chance += len(best) / len(CONDITIONS)
        rows.append({'subject': int(subj), 'recommended': canonical(cond),
                     'top_rated': best, 'hit': bool(hit)})
    n = len(rows)
    return {'subjects': rows, 'n': n, 'hits': hits,
            'hit_rate': hits / n if n else math.nan,
            'chance_hit_rate': chance / n if n else math.nan}


#: quantity -> unit, as scored against the study (model-study issue)
SCORED = {'stance_pct_gait_cycle': '% gait cycle', 'stance_time_s': 's',
          'heel_off_pct_gait_cycle': '% gait cycle', 'step_length_m': 'm',
          'peak_toe_angle_deg': 'deg'}
AGREE_RHO = 0.5


def trend_agrees(model_rho: float, study_rho: float) -> bool:
    """Same sign and both |rho| >= AGREE_RHO."""
    return _agree(model_rho, study_rho) and abs(model_rho) >= AGREE_RHO \
        and abs(study_rho) >= AGREE_RHO


def _none(v: float):
    return None if v is None or not math.isfinite(v) else float(v)


def scoreboard(points: list[dict], study: StudyData, data_dir: str | None = None) -> list[dict]:
    """Per quantity and group: model and study mean per condition, their error (model -
    study), Spearman rho of each against the condition order and whether the trends agree
    (:func:`trend_agrees`). ``points``: dicts with ``condition`` and the SCORED keys (None
    where the model has no verified point). Peak toe angle: Total only (the study's curves)."""
    by = {canonical(p['condition']): p for p in points}
    means = group_means(study)
    peaks = toe_angle_peaks(data_dir) if data_dir else {}
    rows = []
    for q, unit in SCORED.items():
        for g in GROUPS:
            if q == 'peak_toe_angle_deg':
                if g != 'Total' or not peaks:
                    continue
                exp = [peaks.get(c, math.nan) for c in CONDITIONS]
            else:
                exp = means[g][q]
            mod = [by.get(c, {}).get(q) for c in CONDITIONS]
            err = [None if m is None or not math.isfinite(e) else float(m - e)
                   for m, e in zip(mod, exp)]
            mr, er = trend_rho(mod), trend_rho(exp)
            rows.append({'quantity': q, 'unit': unit, 'group': g, 'conditions': list(CONDITIONS),
                         'model': mod, 'study': [_none(e) for e in exp], 'error': err,
                         'model_rho': _none(mr), 'study_rho': _none(er),
                         'agree': trend_agrees(mr, er)})
    return rows


def preference_ranking(points: list[dict], study: StudyData) -> list[dict]:
    """Per group: the conditions ranked by model cost (lowest first, verified points only)
    beside the ranking by mean preference score (highest first), and Spearman rho between
    the cost and the negated mean score (1: the same order)."""
    by = {canonical(p['condition']): p for p in points}
    pref = study.preference
    out = []
    for g, grp in GROUPS.items():
        d = pref if grp is None else pref[pref.group == grp]
        score = d.groupby('condition').score.mean().reindex(list(CONDITIONS))
        cost = [by.get(c, {}).get('cost') for c in CONDITIONS]
        ok = [i for i, c in enumerate(cost) if c is not None]
        rho = math.nan
        if len(ok) >= 3:
            rho = float(stats.spearmanr([cost[i] for i in ok],
                                        [-score.iloc[i] for i in ok]).statistic)
        out.append({'group': g,
                    'model_ranking': [CONDITIONS[i] for i in sorted(ok, key=lambda i: cost[i])],
                    'preference_ranking': list(score.sort_values(ascending=False).index),
                    'mean_scores': [float(s) for s in score], 'rho': _none(rho),
                    'model_first': CONDITIONS[min(ok, key=lambda i: cost[i])] if ok else None})
    return out


def study_speeds(study: StudyData, group: str = 'Total') -> dict[str, float]:
    """Mean measured walking speed [m/s] per condition of a group."""
    return dict(zip(CONDITIONS, group_means(study)[group]['speed_m_s']))
