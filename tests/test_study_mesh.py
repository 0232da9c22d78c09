"""The model study's meshes: points per domain by duration (equal time step) and NLPs whose
domains have different point counts."""
from __future__ import annotations

import math

import numpy as np
import pytest

from toe_opt.collocation.hermite_simpson import simpson_weights
from toe_opt.collocation.options import allocate_points, domain_point_counts
from toe_opt.collocation.transcription import SolveOptions, StepProblem
from toe_opt.model.anthropometry import Anthropometry
from toe_opt.model.gait_domains import domains_for
from toe_opt.solutions.reference import load_reference
from toe_opt.solutions.solution import StepSolution
from toe_opt.tuning.study_sequence import durations_in, step_intervals


def test_intervals_follow_the_domain_durations():
    # the coincident 0 Nm/deg optimum: a 0.62 s swing domain and two short ones
    assert allocate_points([0.62, 0.131, 0.104], 27) == (41, 9, 7)
    pts = allocate_points([0.308, 0.02, 0.237, 0.02, 0.114], 25)
    assert sum((n - 1) // 2 for n in pts) == 25 and all(n % 2 == 1 for n in pts)
    steps = np.array([0.308, 0.02, 0.237, 0.02, 0.114]) / [(n - 1) // 2 for n in pts]
    assert steps.max() < 0.04 and pts[1] == pts[3] == 3   # a 20 ms domain: one interval
    # a zero-length domain still gets its one interval, and the total is kept
    z = allocate_points([0.5, 0.0, 0.5], 10)
    assert z[1] == 3 and sorted(z[::2]) == [9, 11]
    with pytest.raises(ValueError):
        allocate_points([0.1, 0.2, 0.3], 2)


def test_point_counts_are_checked():
    assert domain_point_counts(SolveOptions(nodes_per_domain=7), 3) == [7, 7, 7]
    assert domain_point_counts(SolveOptions(domain_points=(5, 3, 9)), 3) == [5, 3, 9]
    for bad in ((5, 3), (5, 4, 9), (1, 3, 5)):
        with pytest.raises(ValueError):
            domain_point_counts(SolveOptions(domain_points=bad), 3)


def test_durations_map_onto_another_sequence():
    ref = load_reference('9link', 'passive')
    coincident = domains_for('9link', 'coincident')
    d = durations_in(ref, coincident)
    assert len(d) == 3 and np.all(d >= 0)
    assert d.sum() == pytest.approx(ref.traj.durations.sum(), abs=1e-12)
    assert np.allclose(durations_in(ref, ref.domains), ref.traj.durations)
    assert step_intervals('9link', 11) == 25


def test_a_step_with_other_points_in_each_domain_solves_and_is_checked():
    """The paper's passive-toe step at 0.98 Nm/deg on (9, 3, 7, 3, 5) points from the shipped
    reference (11 per domain, resampled): it converges and the saved arrays, times and the
    independent check follow each domain's own count."""
    p = Anthropometry.from_subject(1.83, 80, '9link')
    pts = (9, 3, 7, 3, 5)
    pb = StepProblem(p, SolveOptions(toe='passive', domain_points=pts, max_iter=400))
    assert pb.points == list(pts)
    pb.fix_stiffness(0.98 * 180 / math.pi)
    ref = load_reference('9link', 'passive')
    pb.warm_start(ref.traj, ref.params, dual=False)
    traj, stats = pb.solve()
    assert stats['success'], stats['status']
    assert [q.shape[1] for q in traj.q] == list(pts) == [len(t) for t in traj.t]
    t = np.concatenate(traj.t)
    assert np.all(np.diff(t) >= -1e-12) and t[-1] == pytest.approx(traj.durations.sum())
    sol = StepSolution.from_problem(pb, traj, stats)
    names = [c['name'] for c in sol.verification['checks']]
    assert 'energy residual' in names and 'momentum balance' in names
    # the cost is the effort recomputed from the stored torques with each domain's own
    # Simpson weights and step (the passive toe's spring torque is not charged)
    mg = sol.params.total_mass * 9.81
    actuated = [i - 3 for i, n in enumerate(sol.coord_names) if i >= 3 and 'mtp' not in n]
    effort = sum(Td / ((u.shape[1] - 1) // 2) * float(np.sum(
        simpson_weights(u.shape[1]) * np.sum(u[actuated] ** 2, 0))) / mg
        for u, Td in zip(traj.u, traj.durations))
    assert stats['cost'] == pytest.approx(effort, rel=1e-6)


def test_a_locked_toe_step_reseeds_the_locked_nlp_with_its_own_contact_rows():
    """A locked-toe step (its own contact rows, fewer than a spring step's) resampled onto a
    locked-toe NLP with other points per domain: every force row is read from the source row
    of the same contact point (it was read with the spring's rows: an IndexError)."""
    from dataclasses import replace as dc_replace
    from toe_opt.solutions.reference import toes_flat
    p = Anthropometry.from_subject(1.83, 80, '9link')
    ref = toes_flat(load_reference('9link', 'passive'))
    locked = domains_for('9link', 'paper', True)
    assert any(a.n_constraints != b.n_constraints
               for a, b in zip(locked, domains_for('9link', 'paper')))
    f = [np.arange(1, d.n_constraints + 1, dtype=float)[:, None] * np.ones((1, q.shape[1]))
         for d, q in zip(locked, ref.traj.q)]
    traj = dc_replace(ref.traj, f=f)
    pb = StepProblem(p, SolveOptions(toe='locked', toe_stiffness_lock=True,
                                     domain_points=(5, 3, 7, 3, 5)))
    pb.resequenced_guess(traj, ref.domain_names, ref.params)
    mg = p.total_mass * 9.81
    for d, (V, dom) in enumerate(zip(pb.vars, pb.domains)):
        guess = np.array(pb.opti.debug.value(V['f_s'], pb.opti.initial()))
        assert guess.shape == (dom.n_constraints, pb.points[d])
        # interior points of the domain: the source domain holds the same rows
        want = np.arange(1, dom.n_constraints + 1) / mg
        assert np.allclose(guess[:, 1:-1], want[:, None]), dom.name


def test_a_remeshed_solve_replaces_the_first_only_as_the_same_optimum_or_a_verified_one():
    from types import SimpleNamespace as NS
    from toe_opt.tuning.study_sequence import kept_after_remesh

    def s(cost, ok=True, verified=True):
        return NS(stats={'success': ok, 'cost': cost}, verified=verified)
    assert kept_after_remesh(s(3.2314), s(3.1829))                  # the same optimum, finer
    assert not kept_after_remesh(s(4.4118), s(6.2810))              # another basin
    assert not kept_after_remesh(s(2.9985, verified=False), s(2.79, ok=False))
    assert kept_after_remesh(s(6.06, verified=False), s(6.0836))    # verified where it was not
    assert not kept_after_remesh(s(2.5), s(2.5, verified=False))    # loses its verdict


def test_resampling_follows_the_hermite_simpson_interpolant():
    """A motion the transcription represents exactly (q cubic in time: q' quadratic, q''
    linear) comes out of :func:`resample` exact at any new points; joining the points by
    straight lines does not."""
    from toe_opt.collocation.hermite_simpson import resample
    T, M_old, M_new = 0.4, 7, 13
    c = np.array([[0.1, -0.5, 2.0, -3.0], [0.0, 1.0, 0.5, 4.0]])      # rows: coefficients

    def motion(t):
        q = c[:, :1] + c[:, 1:2] * t + c[:, 2:3] * t ** 2 + c[:, 3:4] * t ** 3
        dq = c[:, 1:2] + 2 * c[:, 2:3] * t + 3 * c[:, 3:4] * t ** 2
        ddq = 2 * c[:, 2:3] + 6 * c[:, 3:4] * t
        return q, dq, ddq
    t_old, t_new = np.linspace(0, T, M_old), np.linspace(0, T, M_new)
    q, dq, ddq = motion(t_old)
    force = np.vstack([t_old ** 2, 1 - t_old])                          # quadratic forces
    q2, dq2, ddq2, (f2,) = resample(q, dq, ddq, (force,), M_new, T)
    for got, want in zip((q2, dq2, ddq2), motion(t_new)):
        np.testing.assert_allclose(got, want, atol=1e-12)
    np.testing.assert_allclose(f2, np.vstack([t_new ** 2, 1 - t_new]), atol=1e-12)
    linear = np.array([np.interp(t_new, t_old, row) for row in q])
    assert np.abs(linear - motion(t_new)[0]).max() > 1e-3


def test_a_warm_start_onto_a_finer_mesh_keeps_the_defects_and_the_impacts():
    """The shipped passive reference (11 points per domain) as the start of a 21-point NLP:
    resampled along its interpolant with its impulses, it breaks a fifth of the equality
    rows a straight-line resampling without impulses broke (1258 rows, up to 2.3), and no
    acceleration bound by more than a few rad/s^2."""
    import casadi as ca
    p = Anthropometry.from_subject(1.83, 80, '9link')
    ref = load_reference('9link', 'passive')
    assert {q.shape[1] for q in ref.traj.q} == {11}
    pb = StepProblem(p, SolveOptions(toe='passive', nodes_per_domain=21))
    pb.fix_stiffness(float(ref.traj.stiffness[0]))
    pb.warm_start(ref.traj, ref.params, dual=False, nearby=True)
    x0, pv = pb._x0, pb._parameters()
    _, g = ca.Function('fg', [pb.opti.x, pb.opti.p], [pb.opti.f, pb.opti.g])(x0, pv)
    g = np.array(g).ravel()
    lbg, ubg = (np.array(b).ravel() for b in pb._bounds(pv))
    viol = np.maximum(lbg - g, 0) + np.maximum(g - ubg, 0)
    eq = lbg == ubg
    assert (viol[eq] > 1e-3).sum() < 400 and viol[eq].max() < 2.0
    assert viol[~eq].max() < 0.1
    # every impact's impulse as the reference had it (per kg)
    imps = [np.asarray(pb.opti.debug.value(lam, pb.opti.initial())).ravel()
            for lam in pb.impulses]
    assert len(imps) == len(ref.traj.impulses) > 0
    for got, want in zip(imps, ref.traj.impulses):
        np.testing.assert_allclose(got * p.total_mass, want, rtol=1e-9, atol=1e-12)
