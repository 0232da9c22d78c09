"""Built-in guess, warm starts across subjects, the paper's sensitivity range, plots, cache.

The reference mesh (11 points per domain) throughout: coarser meshes do not resolve the
motion and their solutions fail verification. Full-size figures are in
scripts/bench_optimizer.py.
"""
import json
import os

import numpy as np
import pytest

from toe_opt.model.anthropometry import Anthropometry
from toe_opt.plots import plot_solution
from toe_opt.solutions.reference import builtin_guess, load_reference
from toe_opt.solutions.solution import StepSolution
from toe_opt.solutions.solution_cache import CacheCorrupt, SolutionCache, solution_key
from toe_opt.collocation.transcription import SolveOptions, StepProblem

COARSE = SolveOptions(nodes_per_domain=11, max_iter=1000)


@pytest.fixture(scope='module')
def nine_link():
    """9-link problem solved from the built-in guess (the shipped reference, same mesh)."""
    pb = StepProblem(Anthropometry.from_subject(1.83, 80.0, '9link'), COARSE)
    used = builtin_guess(pb)
    traj, stats = pb.solve()
    return pb, used, traj, stats


def test_reference_solutions_are_shipped_and_converged():
    for model in ('7link', '9link'):
        ref = load_reference(model)
        assert ref is not None, model
        assert ref.stats['success'] and ref.stats['status'] == 'Solve_Succeeded'
        assert ref.verified, model
        assert ref.traj.x is not None and ref.traj.lam_g is not None
        assert (ref.params.height_m, ref.params.mass_kg) == (1.83, 80.0)


def test_nine_link_converges_from_the_builtin_guess(nine_link):
    pb, used, traj, stats = nine_link
    assert used == 'reference'
    assert stats['success'], stats
    assert stats['max_constraint_violation'] < 1e-5      # IPOPT tol 1e-6 on the scaled NLP
    sol = StepSolution.from_problem(pb, traj, stats)
    assert sol.verified, sol.verification
    s = sol.summary(pb.walker)
    assert s['step_length_m'] >= 0.6 - 1e-6 and s['step_time_s'] <= 0.7 + 1e-6


def test_same_subject_warm_start_is_already_optimal(nine_link):
    pb, _, traj, _ = nine_link
    pb.warm_start(traj)
    _, st = pb.solve()
    assert st['success'] and st['iterations'] <= 2


@pytest.mark.parametrize('height, mass', [(1.62, 80.0), (1.72, 80.0), (1.83, 75.0),
                                          (1.83, 77.0), (1.83, 85.0)])
def test_paper_sensitivity_range_converges(nine_link, height, mass):
    """The paper converged for heights 1.62-1.83 m but for no mass other than 80 kg."""
    pb, _, traj, _ = nine_link
    src = pb.p
    pb.set_subject(Anthropometry.from_subject(height, mass, '9link'))
    try:
        pb.warm_start(traj, src)
        t2, st = pb.solve()
        assert st['success'], (height, mass, st['status'])
        # one jump of -11 % in height takes ~550 iterations; the sweep's continuation chain
        # (tests/test_sweep.py) is the fast path
        assert st['iterations'] < (700 if height < 1.7 else 150)
        sol = StepSolution.from_problem(pb, t2, st)
        assert sol.verified, (height, mass, sol.verification)
        # the answer belongs to the new subject: body weight shows in the forces
        fz0 = sum(t2.f[0][k, 0] for k in (1, 2, 3))
        mg = pb.p.total_mass * 9.81
        assert 0.3 * mg < fz0 < 3 * mg
    finally:
        pb.set_subject(src)


def test_mass_change_warm_start_needs_few_iterations(nine_link):
    pb, _, traj, _ = nine_link
    src = pb.p
    pb.set_subject(Anthropometry.from_subject(1.83, 84.0, '9link'))       # +5 %
    try:
        pb.warm_start(traj, src)
        _, st = pb.solve()
        assert st['success'] and st['iterations'] <= 20, st
    finally:
        pb.set_subject(src)


def test_set_subject_refuses_a_different_structure(nine_link):
    pb = nine_link[0]
    with pytest.raises(ValueError):
        pb.set_subject(Anthropometry.from_subject(1.8, 80.0, '7link'))
    with pytest.raises(ValueError):
        pb.set_subject(Anthropometry.from_subject(1.8, 80.0, '9link', toe_mass=0.3))


def test_progress_callback_reports_and_can_stop(nine_link):
    pb = nine_link[0]
    pb.interpolation_guess()
    seen = []

    def cb(it, cost, inf):
        seen.append((it, cost, inf))
        return it >= 3

    _, st = pb.solve(cb)
    assert st['status'] == 'User_Requested_Stop' and not st['success']
    assert [s[0] for s in seen] == [0, 1, 2, 3]
    assert all(np.isfinite(s[1]) and s[2] >= 0 for s in seen)


def test_plots_are_written(nine_link, tmp_path):
    pb, _, traj, stats = nine_link
    sol = StepSolution.from_problem(pb, traj, stats)
    paths = plot_solution(sol, pb.walker, str(tmp_path))
    assert len(paths) == 2
    for p in paths:
        with open(p, 'rb') as f:
            assert f.read(8) == b'\x89PNG\r\n\x1a\n'
        assert os.path.getsize(p) > 10_000


def test_solution_cache_keys_and_corruption(nine_link, tmp_path):
    pb, _, traj, stats = nine_link
    p = pb.p
    k = solution_key(p, COARSE)
    assert k == solution_key(Anthropometry.from_subject(1.83, 80.0, '9link'), COARSE)
    assert k != solution_key(Anthropometry.from_subject(1.83, 80.5, '9link'), COARSE)
    assert k != solution_key(p, SolveOptions(nodes_per_domain=7))
    # reporting options do not change the answer, so not the key
    assert k == solution_key(p, SolveOptions(nodes_per_domain=11, max_iter=10, print_level=5))
    cache = SolutionCache(str(tmp_path))
    assert cache.load(k) is None
    cache.store(k, StepSolution.from_problem(pb, traj, stats), pb.walker)
    again = cache.load(k)
    assert np.allclose(again.traj.q[2], traj.q[2]) and np.array_equal(again.traj.x, traj.x)
    with open(cache.path(k), 'w') as f:
        f.write('{"truncated": ')
    with pytest.raises(CacheCorrupt):
        cache.load(k)
    assert cache.load(k) is None and os.path.exists(cache.path(k) + '.corrupt')
    with open(cache.path(k) + '.corrupt') as f:
        with pytest.raises(json.JSONDecodeError):
            json.load(f)
