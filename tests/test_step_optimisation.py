"""Hybrid step optimisation: toe stiffness maths, and a solve from the generic guess re-checked
independently."""
import math

import numpy as np
import pytest

from toe_opt.model.anthropometry import Anthropometry
from toe_opt.model.gait_domains import domains_for
from toe_opt.collocation.hermite_simpson import defects, simpson_weights
from toe_opt.solutions.solution import StepSolution
from toe_opt.model.stiffness import DEG, domain_stiffness, profile
from toe_opt.collocation.transcription import SolveOptions, StepProblem
from toe_opt.model.walker import Walker


def test_simpson_weights_integrate_cubics_exactly():
    w = simpson_weights(7)                  # K = 3 intervals
    t = np.linspace(0, 1.5, 7)
    dt = 0.5
    assert dt * np.sum(w * (t ** 3 - 2 * t)) == pytest.approx(1.5 ** 4 / 4 - 1.5 ** 2)
    with pytest.raises(ValueError):
        simpson_weights(4)


def test_hermite_simpson_defects_vanish_on_a_cubic():
    c = np.array([0.3, -1.0, 2.0, 0.5])
    x = lambda t: c[0] + c[1] * t + c[2] * t ** 2 + c[3] * t ** 3       # noqa: E731
    f = lambda t: c[1] + 2 * c[2] * t + 3 * c[3] * t ** 2               # noqa: E731
    a, b = 0.2, 0.9
    e1, e2 = defects(x(a), x((a + b) / 2), x(b), f(a), f((a + b) / 2), f(b), b - a)
    assert abs(e1) < 1e-12 and abs(e2) < 1e-12
    e1, _ = defects(x(a), x((a + b) / 2) + 0.01, x(b), f(a), f((a + b) / 2), f(b), b - a)
    assert abs(e1) == pytest.approx(0.01)


def test_stiffness_of_a_spring_and_undefined_where_the_toe_is_still():
    theta = np.linspace(0.05, 0.4, 9)
    k_true = 59.6                          # N m/rad (1.04 Nm/deg)
    tau = -k_true * theta
    d = domain_stiffness('RTJO_RTO', theta, tau)
    assert d.defined and d.stiffness_nm_per_rad == pytest.approx(k_true)
    assert d.stiffness_nm_per_deg == pytest.approx(1.04, abs=2e-3)
    still = domain_stiffness('LTO_RHO', np.full(5, 0.1 * DEG), np.full(5, 3.0))
    assert not still.defined and math.isnan(still.stiffness_nm_per_rad)
    k = profile(np.array([0.0, 0.2, 1e-4]), np.array([1.0, -2.0, 5.0]))
    assert math.isnan(k[0]) and k[1] == pytest.approx(10.0) and math.isnan(k[2])


def test_contact_sets_are_independent():
    """Stacked contact Jacobians have full row rank in every domain (no redundant rows)."""
    for model in ('7link', '9link'):
        w = Walker(Anthropometry.from_subject(model=model))
        q = w.standing_pose()
        for dom in domains_for(model):
            rows = []
            for c in dom.contacts:
                J = np.array(w.contact(c.side, c.point)(q, 0 * q)[1])
                rows += [J[0], J[1]] if c.axes == 'xz' else [J[1]]
            assert np.linalg.matrix_rank(np.array(rows)) == dom.n_constraints, dom.name


@pytest.fixture(scope='module')
def coarse_7link(tmp_path_factory):
    """7-link, reference mesh, from the generic interpolation guess (not the reference)."""
    pb = StepProblem(Anthropometry.from_subject(1.83, 80.0, '7link'),
                     SolveOptions(nodes_per_domain=11, max_iter=1000))
    pb.interpolation_guess(0.6, 0.7)
    traj, stats = pb.solve()
    path = str(tmp_path_factory.mktemp('sol') / 'step7.json')
    StepSolution.from_problem(pb, traj, stats).save(path, pb.walker)
    return pb, path


def test_coarse_7link_converges_from_the_generic_guess(coarse_7link):
    pb, path = coarse_7link
    sol = StepSolution.load(path)
    s = sol.summary(pb.walker)
    assert s['converged'] and s['ipopt_status'] == 'Solve_Succeeded'
    assert s['verified'] is True, sol.verification
    assert s['step_length_m'] >= 0.6 - 1e-6 and s['step_time_s'] <= 0.7 + 1e-6
    assert 0.5 < s['speed_m_s'] < 1.6
    assert s['cost'] > 0
    assert [d['name'] for d in s['domains']] == ['LTO_RHO', 'RHO_LHS', 'LHS_LTS', 'LTS_RTO']


def test_saved_solution_satisfies_physics_when_rechecked(coarse_7link):
    """Re-evaluate the saved arrays with numpy: dynamics, contact, friction, periodicity."""
    pb, path = coarse_7link
    sol = StepSolution.load(path)
    w = Walker(sol.params)
    mu = pb.opt.friction
    tol_f = 1e-6 * sol.params.total_mass * 9.81       # forces: 1e-6 body weight [N]
    for k, dom in enumerate(domains_for(sol.model)):
        q, dq, ddq, u, f = (getattr(sol.traj, n)[k] for n in ('q', 'dq', 'ddq', 'u', 'f'))
        for j in range(q.shape[1]):
            M = np.array(w.mass_matrix(q[:, j]))
            h = np.array(w.bias(q[:, j], dq[:, j])).ravel()
            Jrows, fz_side, fx_side, row = [], {'r': 0.0, 'l': 0.0}, {'r': [], 'l': []}, 0
            for c in dom.contacts:
                phi, J, _ = (np.array(v) for v in w.contact(c.side, c.point)(q[:, j], dq[:, j]))
                assert abs(phi[1, 0]) < 1e-6                 # on the ground, every point
                if c.axes == 'xz':
                    Jrows.append(J[0]); fx_side[c.side].append(f[row, j]); row += 1
                Jrows.append(J[1]); fz_side[c.side] += f[row, j]
                assert f[row, j] >= -tol_f                    # unilateral
                row += 1
            Jc = np.array(Jrows)
            resid = M @ ddq[:, j] + h - w.B @ u[:, j] - Jc.T @ f[:, j]
            assert np.max(np.abs(resid)) < 1e-4 * (1 + np.max(np.abs(h)))
            assert np.max(np.abs(Jc @ dq[:, j])) < 1e-6     # contacts stationary
            for s in 'rl':
                for fx in fx_side[s]:
                    assert abs(fx) <= mu * fz_side[s] + tol_f
    R = w.relabel()
    q0, qe = sol.traj.q[0][:, 0], sol.traj.q[-1][:, -1]
    dq0, dqe = sol.traj.dq[0][:, 0], sol.traj.dq[-1][:, -1]
    assert np.allclose((R @ qe)[1:], q0[1:], atol=1e-6)
    assert np.allclose(R @ dqe, dq0, atol=1e-6)
