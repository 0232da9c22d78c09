"""Model-vs-experiment comparison (toe_study.model_comparison): trends, agreement, hit rates."""
import math
import os

import numpy as np
import pandas as pd
import pytest

from toe_study.conditions import CONDITIONS
from toe_study.model_comparison import (compare, group_means, preference_agreement,
                                        toe_angle_peaks, trend_rho)
from toe_study.study_data import load_study

DATA = os.path.join(os.path.dirname(__file__), 'fixtures', 'toe_experiment')


@pytest.fixture(scope='module')
def study():
    return load_study(DATA)


def test_trend_rho_sign_and_undefined():
    assert trend_rho([1, 2, 3, 4, 5]) == pytest.approx(1.0)
    assert trend_rho([5, 4, 3, 2, 1]) == pytest.approx(-1.0)
    assert math.isnan(trend_rho([2.0, 2.0, 2.0, 2.0, 2.0]))      # constant: no trend
    assert math.isnan(trend_rho([1.0, None, None, None, 2.0]))   # too few values
    assert trend_rho([1, 3, 2, 4, 5]) == pytest.approx(0.9)


def test_group_means_match_the_published_table(study):
    m = group_means(study)
    s = study.spatiotemporal
    for i, c in enumerate(CONDITIONS):
        d = s[s.condition == c]
        assert m['Total']['stance_time_s'][i] == pytest.approx(d.stance_time_s.mean())
        assert m['Total']['heel_off_pct_gait_cycle'][i] == pytest.approx(
            100 * d.heel_off_fraction.mean())
    # the study's heel-off moves later as the toe stiffens (paper Table 5 direction)
    assert m['Total']['heel_off_pct_gait_cycle'][0] < m['Total']['heel_off_pct_gait_cycle'][-1]


def test_toe_angle_peaks_fall_with_stiffness():
    peaks = toe_angle_peaks(DATA)
    assert set(peaks) == {'0', '0.56', '0.98', '1.4'}          # no curve for the locked toe
    assert peaks['0'] > peaks['0.56'] > peaks['0.98'] > peaks['1.4'] > 10.0


def _points(values: dict) -> list[dict]:
    ks = [0.0, 0.56, 0.98, 1.4, 'inf']
    return [{'k_nm_per_deg': k, **{q: v[i] for q, v in values.items()}}
            for i, k in enumerate(ks)]


def test_compare_agrees_only_on_matching_signs(study):
    """Agreement: the same sign and both |rho| >= 0.5 (a weak model trend does not count)."""
    up = [1.0, 2.0, 3.0, 4.0, 5.0]
    pts = _points({'heel_off_pct_gait_cycle': [48.6] * 5,            # pinned: constant
                   'stance_pct_gait_cycle': up, 'stance_time_s': [1.0, 3.0, 2.0, 2.5, 1.5],
                   'step_length_m': up[::-1], 'speed_m_s': up[::-1],
                   'peak_toe_angle_deg': [40, 30, 20, 10, 0], 'peak_toe_torque_nm': up})
    rows = compare(pts, study, DATA)
    by = {(r['quantity'], r['group']): r for r in rows}
    ho = by[('heel_off_pct_gait_cycle', 'Total')]
    assert ho['model_rho'] is None and not ho['agree'] and 'constant' in ho['note']
    assert ho['experiment_rho'] > 0
    sp = by[('speed_m_s', 'Total')]
    assert sp['model_rho'] == pytest.approx(-1.0)
    assert sp['agree'] == (sp['experiment_rho'] <= -0.5)
    st = by[('stance_pct_gait_cycle', 'Total')]
    assert st['agree'] == (st['experiment_rho'] >= 0.5)
    stt = by[('stance_time_s', 'Total')]                # rho +0.1: the sign alone is not enough
    assert stt['model_rho'] == pytest.approx(0.1) and stt['experiment_rho'] > 0.5
    assert not stt['agree']
    toe = by[('peak_toe_angle_deg', 'Total')]
    assert toe['conditions'] == ['0', '0.56', '0.98', '1.4'] and toe['agree']
    assert by[('peak_toe_torque_nm', 'Total')]['experiment_rho'] is None
    assert {r['group'] for r in rows} == {'Total', 'Group 1', 'Group 2'}


def test_compare_needs_all_five_conditions(study):
    pts = _points({'stance_time_s': [1, 2, 3, 4, 5]})[:4]
    with pytest.raises(ValueError, match='inf'):
        compare(pts, study)


def test_preference_agreement_counts_ties_in_the_chance_rate():
    pref = pd.DataFrame({'subject': [1] * 5 + [2] * 5, 'condition': list(CONDITIONS) * 2,
                         'score': [5, 4, 3, 2, 1] + [3, 5, 5, 1, 1]})
    r = preference_agreement({1: '0', 2: '1.4'}, pref)
    assert r['hits'] == 1 and r['hit_rate'] == 0.5
    assert r['chance_hit_rate'] == pytest.approx((1 / 5 + 2 / 5) / 2)
    assert r['subjects'][1]['top_rated'] == ['0.56', '0.98']
    assert np.isfinite(r['chance_hit_rate'])
