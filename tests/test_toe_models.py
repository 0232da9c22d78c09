"""Spring toe models in the step NLP (toe_opt.model.toe_models): the spring law holds at every
point, springs are not charged as effort, the variable-stiffness device creates no energy,
and every solution passes the independent physics check."""
import math

import numpy as np
import pytest

from toe_opt.model.anthropometry import Anthropometry
from toe_opt.solutions.gait_metrics import gait_metrics
from toe_opt.collocation.hermite_simpson import simpson_weights
from toe_opt.solutions.reference import load_reference
from toe_opt.solutions.solution import StepSolution
from toe_opt.model.stiffness import DEG
from toe_opt.model.toe_models import SpringSetting, toe_rows
from toe_opt.collocation.transcription import SolveOptions, StepProblem

NOMINAL = Anthropometry.from_subject(1.83, 80.0, '9link')


def _effort(sol: StepSolution, rows) -> float:
    """Sum of squared torques of ``rows`` over the step / m g, by Simpson (as the NLP)."""
    mg = sol.params.total_mass * 9.81
    total = 0.0
    for u, T in zip(sol.traj.u, sol.traj.durations):
        M = u.shape[1]
        total += T / ((M - 1) // 2) * float(np.sum(simpson_weights(M) * np.sum(u[rows] ** 2, 0)))
    return total / mg


@pytest.fixture(scope='module')
def passive():
    pb = StepProblem(NOMINAL, SolveOptions(toe='passive', max_iter=500))
    seed = load_reference('9link', 'passive')
    assert seed is not None, 'shipped passive reference missing (make_reference.py --toe passive)'
    pb.warm_start(seed.traj, seed.params)
    pb.fix_stiffness(0.98 / DEG)
    traj, st = pb.solve()
    return pb, StepSolution.from_problem(pb, traj, st)


def test_fixed_spring_obeys_its_law_and_is_not_charged(passive):
    pb, sol = passive
    assert sol.stats['success'] and sol.verified, sol.verification
    k = 0.98 / DEG
    assert sol.traj.stiffness == pytest.approx([k], rel=1e-9)
    rows = toe_rows(sol.coord_names)
    for q, u in zip(sol.traj.q, sol.traj.u):
        for side, r in rows.items():
            np.testing.assert_allclose(u[r], -k * q[r + 3], atol=1e-6)
    charged = [r for r in range(pb.walker.nu) if r not in rows.values()]
    assert _effort(sol, charged) == pytest.approx(sol.stats['cost'], rel=1e-6)
    assert _effort(sol, list(range(pb.walker.nu))) > sol.stats['cost'] * 1.01
    m = gait_metrics(sol, pb.walker)
    # a linear spring returns what it stores: no net toe work over a gait cycle
    stored = 0.5 * k * math.radians(m['peak_toe_angle_deg']) ** 2
    assert abs(m['toe_work_j']) < 0.02 * stored + 0.05
    assert 0 < m['heel_off_pct_gait_cycle'] < m['stance_pct_gait_cycle'] < 100


def test_freeing_k_never_costs_more(passive):
    pb, fixed = passive
    pb.warm_start(fixed.traj, fixed.params)
    pb.fix_stiffness(None)
    traj, st = pb.solve()
    sol = StepSolution.from_problem(pb, traj, st)
    assert st['success'] and sol.verified
    assert st['cost'] <= fixed.stats['cost'] + 1e-6
    assert 0 <= traj.stiffness[0] <= SpringSetting().k_hi


def test_variable_stiffness_device_adds_no_energy():
    pb = StepProblem(NOMINAL, SolveOptions(toe='per-domain', max_iter=500))
    seed = load_reference('9link', 'per-domain') or load_reference('9link', 'passive')
    pb.warm_start(seed.traj, seed.params)
    traj, st = pb.solve()
    sol = StepSolution.from_problem(pb, traj, st)
    assert st['success'] and sol.verified, sol.verification
    k = traj.stiffness
    assert len(k) == len(pb.domains) and (k >= -1e-8).all()
    rows = toe_rows(sol.coord_names)
    for d in range(len(k)):
        q_end = traj.q[d][:, -1]
        dk = k[(d + 1) % len(k)] - k[d]
        for r in rows.values():
            assert dk * q_end[r + 3] ** 2 <= 1e-6
    # a device that cannot inject energy does net non-positive toe work over a cycle
    assert gait_metrics(sol, pb.walker)['toe_work_j'] < 0.5


def test_spring_settings_and_models_are_checked():
    assert SpringSetting.at(None).k_lo == 0 and not SpringSetting.at(None).fixed
    assert SpringSetting.at(2.0).fixed
    for bad in (-1.0, math.inf, math.nan):
        with pytest.raises(ValueError):
            SpringSetting.at(bad)
    with pytest.raises(ValueError, match='9-link'):
        StepProblem(Anthropometry.from_subject(1.83, 80.0, '7link'), SolveOptions(toe='passive'))
    with pytest.raises(ValueError, match='toe model'):
        StepProblem(NOMINAL, SolveOptions(toe='springy'))


def test_a_damped_spring_toe_adds_minus_b_times_its_rate():
    """tau = -k theta - b theta' at every point (toe_damping_nm_s_per_rad): the rows vanish
    at that torque and miss by b theta' at the undamped spring's."""
    import casadi as ca
    from toe_opt.model.toe_models import ToeJoint
    names = ['x', 'z', 'pitch', 'r_hip', 'r_knee', 'r_ankle', 'r_mtp',
             'l_hip', 'l_knee', 'l_ankle', 'l_mtp']
    ti = ca.Opti()
    toe = ToeJoint('passive', names, 1, ti, ti.parameter(2), 10.0)     # torque unit 1 N m
    u_s, q, dq = ti.variable(8, 3), ti.variable(11, 3), ti.variable(11, 3)
    n_before = ti.ng
    toe.constrain(ti, 0, u_s, q, dq, damping=0.3)
    rows = ca.Function('g', [ti.x], [ti.g[n_before:]])
    k, theta, rate = 50.0, np.array([0.2, -0.1, 0.05]), np.array([1.0, 4.0, -2.0])

    def at(u_toe):
        ti.set_initial(toe.k_s, k)
        ti.set_initial(u_s, 0)
        for r in toe_rows(names).values():
            ti.set_initial(q[r + 3, :], theta)
            ti.set_initial(dq[r + 3, :], rate)
            ti.set_initial(u_s[r, :], u_toe)
        return np.asarray(rows(ti.debug.value(ti.x, ti.initial()))).ravel()

    assert at(-k * theta - 0.3 * rate) == pytest.approx(0, abs=1e-12)
    assert at(-k * theta) == pytest.approx(np.tile(0.3 * rate, 2), abs=1e-12)
    with pytest.raises(ValueError, match='damping'):
        toe.constrain(ti, 0, u_s, q, dq, damping=-0.1)
