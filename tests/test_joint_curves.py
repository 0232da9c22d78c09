"""Stance-phase joint-angle curves: the model's (from a solved step) and the study's, and
the R^2 / RMS fit between them."""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

from toe_opt.model.stiffness import DEG
from toe_opt.solutions.reference import load_reference
from toe_opt.solutions.stance_curves import stance_curves
from toe_study.joint_curves import (_condition_from_code, _number, curve_scores, fit,
                                    group_stance_curves, load_angle_curves, stance_curve)

STUDY = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'fixtures',
                     'toe_experiment')                  # a copy of the shared originals


def _raw(sol, name):
    i = sol.coord_names.index(name)
    return np.concatenate([q[i] for q in sol.traj.q]) / DEG


def test_model_stance_runs_from_left_heel_strike_to_left_toe_off():
    sol = load_reference('9link', 'passive')
    c = stance_curves(sol, samples=41)
    assert set(c) == {'hip', 'knee', 'ankle', 'toe'} and all(len(v) == 41 for v in c.values())
    t_lhs = float(np.cumsum(sol.traj.durations)[sol.domain_names.index('RHO_LHS')])
    t = np.concatenate(sol.traj.t)
    k = int(np.argmin(abs(t - t_lhs)))
    for j in ('hip', 'knee', 'ankle'):
        # starts at the left joint at its heel strike, ends at the right joint at its toe-off
        assert c[j][0] == pytest.approx(_raw(sol, f'l_{j}')[k], abs=1e-6)
        assert c[j][-1] == pytest.approx(_raw(sol, f'r_{j}')[-1], abs=1e-6)
        # the seam (left at the step's end = right at its start, by the periodic leg swap)
        assert _raw(sol, f'l_{j}')[-1] == pytest.approx(_raw(sol, f'r_{j}')[0], abs=3.0)
    assert 'toe' not in stance_curves(load_reference('7link'))


def test_fit_figures():
    s = np.sin(np.linspace(0, 3, 51)) * 20
    assert fit(s, s) == {'r2': 1.0, 'rms_deg': 0.0, 'r2_shape': 1.0, 'rms_shape_deg': 0.0}
    f = fit(s + 5.0, s)
    assert f['rms_deg'] == pytest.approx(5.0) and f['r2'] < 1.0
    assert f['r2_shape'] == pytest.approx(1.0) and f['rms_shape_deg'] == pytest.approx(0.0)
    flat = fit(np.full(51, s.mean()), s)
    assert flat['r2'] == pytest.approx(0.0, abs=1e-12)       # the study mean explains nothing
    assert fit(s[::2], s)['r2'] > 0.99                         # resampled to the study's length
    assert math.isnan(fit(s, np.ones(51))['r2'])


def test_stance_curve_cuts_the_cycle_at_the_stance_fraction():
    cycle = np.linspace(0.0, 100.0, 101)                       # value = % gait cycle
    y = stance_curve(cycle, 0.6, samples=7)
    assert y == pytest.approx(np.linspace(0.0, 60.0, 7))


def test_published_cells_and_file_codes():
    assert _number('=38.969131--7.00775') == pytest.approx(45.976881)
    assert _number('=34.107896+12.098498') == pytest.approx(46.206394)
    assert _number(3) == 3.0 and math.isnan(_number('n/a')) and math.isnan(_number(None))
    assert [_condition_from_code(c) for c in ('0', '056', '098', '14', 'inf', '0.56')] == \
        ['0', '0.56', '0.98', '1.4', 'inf', '0.56']
    with pytest.raises(ValueError):
        _condition_from_code('077')


def test_study_curves_and_scores():
    from toe_study.model_comparison import GROUPS
    from toe_study.study_data import load_study
    study = load_study(STUDY)
    curves = load_angle_curves(STUDY)
    assert {j for j, _ in curves} == {'hip', 'knee', 'ankle', 'toe'}
    assert ('toe', '0') not in curves and ('toe', 'inf') not in curves   # see the module doc
    assert all(df.shape == (101, 20) for df in curves.values())
    means = group_stance_curves(curves, study)
    knee = means[('knee', '0.98')]
    assert knee.min() < -35 and knee[0] > -10           # flexes towards toe-off (- flexion)
    assert means[('hip', '0.98')][0] > 20               # flexed at heel strike
    # the study's own mean curves as the "model": a perfect score; shifted: shape only
    points = [{'condition': c, 'stance_curves_deg': {
        j: list(means[(j, c)] + (10.0 if j == 'ankle' else 0.0))
        for j in ('hip', 'knee', 'ankle', 'toe') if (j, c) in means}}
        for c in ('0', '0.56', '0.98', '1.4', 'inf')]
    rows = {(r['joint'], r['group']): r for r in curve_scores(points, study, curves, GROUPS)}
    assert rows[('hip', 'Total')]['mean_r2'] == pytest.approx(1.0)
    assert rows[('ankle', 'Total')]['scored'] == 'r2_shape'
    assert rows[('ankle', 'Total')]['mean_r2'] == pytest.approx(1.0)
    assert rows[('ankle', 'Total')]['per_condition']['0.98']['rms_deg'] == pytest.approx(10.0)
    assert set(rows[('toe', 'Total')]['per_condition']) == {'0.56', '0.98', '1.4'}
    assert rows[('hip', 'Group 1')]['mean_r2'] < 1.0    # the Total curves against one group
