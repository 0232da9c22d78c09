"""Loaders for the toe-stiffness study's published per-subject spreadsheets.

The files (``../shared/data/toe_experiment/``) are read as the authors published them and
turned into tidy ``pandas`` tables: one row per subject (and condition), SI units where a
unit exists (height m, mass kg, times s, lengths m, speed m/s); heel-off timing is a fraction
of the gait cycle, as in the source. Anything that does not look like the published layout
raises :class:`StudyDataError` with the file, sheet and what is wrong.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .conditions import CONDITIONS, canonical

PREFERENCE_FILE = '01. Preference.xlsx'
TIME_FILE = '02. Time_data_summary.xlsx'

#: Spatiotemporal columns of ``02. Time_data_summary.xlsx`` -> our names and units.
TIME_COLUMNS: dict[str, str] = {
    'Left_Stance_Time_MEAN': 'stance_time_s',
    'Left_Swing_Time_MEAN': 'swing_time_s',
    'LeftStep_MEAN': 'step_length_m',
    'StrideVectors_MEAN': 'stride_length_m',
    'walking_time_MEAN': 'walking_time_s',
    'walking_speed': 'speed_m_s',
    'HeelOff_Timing': 'heel_off_fraction',
}

GROUP_TALL = 'group1_tall'
GROUP_SHORT = 'group2_short'


class StudyDataError(ValueError):
    """The study data is missing, malformed or not in the published layout."""


@dataclass(frozen=True)
class StudyData:
    """The study tables.

    ``subjects``: subject (int), gender, height_m, mass_kg, group.
    ``preference``: long table subject, condition, score (1..5).
    ``spatiotemporal``: long table subject, condition and the ``TIME_COLUMNS`` values.
    """

    subjects: pd.DataFrame
    preference: pd.DataFrame
    spatiotemporal: pd.DataFrame


def _read_sheet(path: str, sheet: str, header: int) -> pd.DataFrame:
    if not os.path.isfile(path):
        raise StudyDataError(f'{path}: file not found')
    try:
        return pd.read_excel(path, sheet_name=sheet, header=header)
    except ValueError as exc:  # pandas raises ValueError for a missing sheet
        raise StudyDataError(f'{path}: cannot read sheet {sheet!r}: {exc}') from exc


def _require_columns(df: pd.DataFrame, cols, where: str) -> None:
    missing = [c for c in cols if c not in df.columns]
    if missing:
        raise StudyDataError(f'{where}: missing columns {missing}; found {list(df.columns)}')


def median_height_groups(heights_m: np.ndarray) -> np.ndarray:
    """Group label per subject: the taller half vs the shorter half (median split).

    The published group figures come from this split (see the data README). Ties at the
    median would make the split ambiguous, which is reported as an error.
    """
    h = np.asarray(heights_m, dtype=float)
    order = np.argsort(-h, kind='stable')
    half = len(h) // 2
    if len(h) % 2 or (half and h[order[half - 1]] == h[order[half]]):
        raise StudyDataError('median height split is ambiguous (odd count or tie at the median)')
    groups = np.full(len(h), GROUP_SHORT, dtype=object)
    groups[order[:half]] = GROUP_TALL
    return groups


def load_preferences(path: str, sheet: str = 'data') -> tuple[pd.DataFrame, pd.DataFrame]:
    """Read ``01. Preference.xlsx``: (subjects table, long preference table)."""
    raw = _read_sheet(path, sheet, header=1)
    raw.columns = [str(c).strip() for c in raw.columns]
    _require_columns(raw, ['Subject', 'gender', 'Height', 'Mass'], f'{path}[{sheet}]')
    cond_cols = {}
    for col in raw.columns[4:]:
        try:
            cond_cols[col] = canonical(col)
        except ValueError:
            continue
    if sorted(cond_cols.values(), key=CONDITIONS.index) != list(CONDITIONS):
        raise StudyDataError(f'{path}[{sheet}]: expected one column per condition {CONDITIONS}, '
                             f'found {list(cond_cols)}')
    raw = raw.dropna(subset=['Subject'])
    values = raw[list(cond_cols)].apply(pd.to_numeric, errors='coerce')
    if values.isna().any().any() or raw[['Height', 'Mass']].isna().any().any():
        bad = raw.loc[values.isna().any(axis=1) | raw[['Height', 'Mass']].isna().any(axis=1),
                      'Subject'].tolist()
        raise StudyDataError(f'{path}[{sheet}]: missing or non-numeric values for subjects {bad}')
    if ((values < 1) | (values > 5) | (values != values.round())).any().any():
        raise StudyDataError(f'{path}[{sheet}]: scores must be integers 1..5')
    subjects = pd.DataFrame({
        'subject': raw['Subject'].astype(int).to_numpy(),
        'gender': raw['gender'].astype(str).str.strip().to_numpy(),
        'height_m': raw['Height'].astype(float).to_numpy() / 100.0,
        'mass_kg': raw['Mass'].astype(float).to_numpy(),
    })
    if subjects.subject.duplicated().any():
        raise StudyDataError(f'{path}[{sheet}]: duplicate subject numbers')
    subjects['group'] = median_height_groups(subjects.height_m.to_numpy())
    long = values.set_axis(list(cond_cols.values()), axis=1)
    long.insert(0, 'subject', subjects.subject.to_numpy())
    long = long.melt(id_vars='subject', var_name='condition', value_name='score')
    long['score'] = long.score.astype(int)
    return subjects, long


def load_spatiotemporal(path: str, n_subjects: int, sheet: str = 'Total') -> pd.DataFrame:
    """Read ``02. Time_data_summary.xlsx``: long table, one row per subject and condition.

    The sheet lists, per condition, one row per subject in subject order 1..n.
    """
    raw = _read_sheet(path, sheet, header=0)
    raw.columns = [str(c).strip() for c in raw.columns]
    _require_columns(raw, ['CONDITION', *TIME_COLUMNS], f'{path}[{sheet}]')
    raw = raw.dropna(subset=['CONDITION'])
    try:
        cond = raw['CONDITION'].map(canonical)
    except ValueError as exc:
        raise StudyDataError(f'{path}[{sheet}]: {exc}') from exc
    counts = cond.value_counts()
    if set(counts.index) != set(CONDITIONS) or (counts != n_subjects).any():
        raise StudyDataError(f'{path}[{sheet}]: unbalanced design, rows per condition '
                             f'{counts.to_dict()} (expected {n_subjects} for each of {CONDITIONS})')
    values = raw[list(TIME_COLUMNS)].apply(pd.to_numeric, errors='coerce')
    if values.isna().any().any():
        rows = [int(i) + 2 for i in values.index[values.isna().any(axis=1)]]
        raise StudyDataError(f'{path}[{sheet}]: missing or non-numeric values in rows {rows}')
    out = values.rename(columns=TIME_COLUMNS)
    out.insert(0, 'condition', cond.to_numpy())
    out.insert(0, 'subject', raw.groupby(cond).cumcount().to_numpy() + 1)
    return out.reset_index(drop=True)


def load_study(data_dir: str) -> StudyData:
    """Load preference and spatiotemporal tables from the study data directory."""
    subjects, pref = load_preferences(os.path.join(data_dir, PREFERENCE_FILE))
    spat = load_spatiotemporal(os.path.join(data_dir, TIME_FILE), n_subjects=len(subjects))
    if set(spat.subject) != set(subjects.subject):
        raise StudyDataError('subjects of the spatiotemporal table do not match the survey')
    groups = subjects.set_index('subject').group
    pref = pref.assign(group=pref.subject.map(groups))
    spat = spat.assign(group=spat.subject.map(groups))
    return StudyData(subjects=subjects, preference=pref, spatiotemporal=spat)
