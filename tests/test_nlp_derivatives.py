"""Per-block NLP derivatives equal CasADi's own; the disk cache of them is never trusted."""
import os

import casadi as ca
import numpy as np
import pytest

from toe_opt.collocation import ipopt_solver
from toe_opt.collocation.solver_cache import SolverCache, entry_key
from toe_opt.collocation.transcription import SolveOptions, StepProblem
from toe_opt.model.anthropometry import Anthropometry


@pytest.mark.parametrize('model, toe', [('9link', 'per-domain'), ('7link', 'actuated')])
def test_block_derivatives_equal_casadi_on_a_coarse_mesh(model, toe, tmp_path, monkeypatch):
    monkeypatch.setenv('TOETUNE_SOLVER_CACHE', str(tmp_path))
    opts = SolveOptions(nodes_per_domain=3, toe=toe)
    pb = StepProblem(Anthropometry.from_subject(1.75, 70.0, model), opts)
    ours = pb.derivative_functions()
    ref = StepProblem(Anthropometry.from_subject(1.75, 70.0, model),
                      SolveOptions(nodes_per_domain=3, toe=toe, derivatives='casadi'))
    solver, _ = ref._solver(False)
    rng = np.random.default_rng(1)
    x = rng.normal(scale=0.3, size=pb.opti.nx)
    p = pb.parameter_values
    lam_g = rng.normal(size=pb.opti.ng)
    h_ref = solver.get_function('nlp_hess_l')(x, p, 0.7, lam_g)
    h = ours['hess_lag'](x, p, 0.7, lam_g)
    assert h.sparsity() == h_ref.sparsity()
    assert float(ca.norm_inf(h - h_ref)) <= 1e-12 * float(ca.norm_inf(h_ref))
    g_ref, j_ref = solver.get_function('nlp_jac_g')(x, p)
    g, j = ours['jac_g'](x, p)
    assert float(ca.norm_inf(j - j_ref)) <= 1e-12 * float(ca.norm_inf(j_ref))
    assert float(ca.norm_inf(g - g_ref)) <= 1e-12 * max(1.0, float(ca.norm_inf(g_ref)))
    f_ref, gr_ref = solver.get_function('nlp_grad_f')(x, p)
    f, gr = ours['grad_f'](x, p)
    assert abs(float(f - f_ref)) <= 1e-12 * abs(float(f_ref))
    assert float(ca.norm_inf(gr - gr_ref)) <= 1e-12 * float(ca.norm_inf(gr_ref))


def test_disk_cache_is_used_checked_and_rebuilt_when_damaged(tmp_path, monkeypatch):
    monkeypatch.setenv('TOETUNE_SOLVER_CACHE', str(tmp_path))
    monkeypatch.setattr(ipopt_solver, '_SOLVERS', {})
    opts = SolveOptions(nodes_per_domain=3)
    params = Anthropometry.from_subject(1.83, 80.0, '7link')
    pb = StepProblem(params, opts)
    pb.derivative_functions()
    assert pb.derivatives_from == 'built'
    files = os.listdir(tmp_path)
    assert len(files) == 1 and files[0].endswith('.casadi')
    # a new process (an empty in-process table) loads it
    monkeypatch.setattr(ipopt_solver, '_SOLVERS', {})
    pb2 = StepProblem(params, opts)
    pb2.derivative_functions()
    assert pb2.derivatives_from == 'disk cache'
    # a damaged entry is rebuilt, never trusted
    path = os.path.join(tmp_path, files[0])
    with open(path, 'r+b') as f:
        f.seek(os.path.getsize(path) // 2)
        f.write(b'garbage')
    monkeypatch.setattr(ipopt_solver, '_SOLVERS', {})
    pb3 = StepProblem(params, opts)
    pb3.derivative_functions()
    assert pb3.derivatives_from == 'built'
    # other options are another entry
    assert entry_key(ipopt_solver.structure_key(pb3)) != entry_key(
        ipopt_solver.structure_key(StepProblem(params, SolveOptions(nodes_per_domain=5))))


def test_an_entry_of_another_nlp_is_refused(tmp_path):
    """The check on load compares the entry's (f, g) with the fresh NLP's at fixed points."""
    pb7 = StepProblem(Anthropometry.from_subject(1.83, 80.0, '7link'),
                      SolveOptions(nodes_per_domain=3))
    fns = pb7.derivative_functions()
    cache = SolverCache(str(tmp_path))
    cache.store('k', fns)
    ti = pb7.opti
    assert cache.load('k', ca.Function('fg', [ti.x, ti.p], [ti.f, ti.g]),
                      pb7.parameter_values) is not None
    # the same sizes, another function: g scaled
    other = ca.Function('fg', [ti.x, ti.p], [ti.f, 1.001 * ti.g])
    assert cache.load('k', other, pb7.parameter_values) is None

