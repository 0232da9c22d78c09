"""IPOPT solvers of the step NLP, built once per structure and process.

A structure is the model, its overridden body parameters and every transcription option
(the subject, the gait bounds and the toe spring are NLP parameters). Its derivative
Functions come from the disk cache or are built (:mod:`toe_opt.collocation.solver_cache`,
:mod:`toe_opt.collocation.nlp_derivatives`); a cold and a warm solver (other IPOPT start
options) share them.
"""
from __future__ import annotations

import time
from dataclasses import asdict

import casadi as ca

from .cache_budget import enforce as enforce_budget, touch
from .compiled_derivatives import load as load_compiled, start_build
from .heap import keep_freed_memory
from .nlp_derivatives import NlpDerivatives
from .progress import IterationCallback
from .solver_cache import SolverCache, entry_key

# (structure key, warm) -> (nlpsol Function, IterationCallback); ('derivatives', key) -> dict
_SOLVERS: dict = {}
# structure key -> where its derivatives' C stands: {'code': 'compiled' | 'compiling' |
# 'failed' | 'off', 'dir', 'entry', 'checked' (time.monotonic of the last look)}
_CODE: dict = {}
LOOK_EVERY_S = 2.0                 # how often a solve looks for a library being compiled


def structure_key(pb) -> tuple:
    """What makes a new NLP structure (a new solver): model, overrides, options."""
    o = asdict(pb.opt)
    for k in ('min_travel_m', 'max_step_time_s'):     # NLP parameters, not structure
        o.pop(k)
    o['joint_bounds'] = tuple(sorted((k, tuple(v)) for k, v in o['joint_bounds'].items()))
    o['min_domain_times'] = tuple(sorted(o['min_domain_times'].items()))
    o['domain_points'] = tuple(int(n) for n in o['domain_points'])
    return (pb.p.model, pb.overrides(pb.p), tuple(sorted(o.items())))


def ipopt_options(opt, warm: bool) -> dict:
    ipopt = {'max_iter': opt.max_iter, 'tol': opt.tol, 'print_level': opt.print_level,
             'mu_strategy': 'adaptive', 'linear_solver': 'mumps', 'sb': 'yes'}
    if opt.max_wall_time_s > 0:
        ipopt['max_wall_time'] = float(opt.max_wall_time_s)
    if warm == 'primal':
        # a near-feasible primal guess without multipliers (another contact sequence or a
        # homotopy step): a small barrier keeps IPOPT next to it (cold, mu 0.1, it left
        # such guesses for costs ten times higher and stalled MUMPS). The barrier falls
        # monotonically: with the adaptive rule it dropped to 1e-11 within 60 iterations
        # while the iterate was still far from the optimum, and IPOPT then crept (a
        # speed-matched solve from the paper-formulation reference: still at 3.6605 after
        # 912 iterations; monotone: 215 iterations, 3.6348, verified. README, model study)
        ipopt.update({'mu_init': 1e-3, 'bound_push': 1e-6, 'bound_frac': 1e-6,
                      'mu_strategy': 'monotone'})
    elif warm:
        # primal-dual start next to a solution: small barrier, no push off the bounds
        ipopt.update({'warm_start_init_point': 'yes', 'mu_init': 1e-6,
                      'warm_start_bound_push': 1e-9, 'warm_start_slack_bound_push': 1e-9,
                      'warm_start_mult_bound_push': 1e-9})
    return ipopt


def derivative_functions(pb, log=None) -> dict:
    """nlp (x, p) -> (f, g), grad_f, jac_g, hess_lag of ``pb``'s structure: from this
    process, else the disk cache (checked against ``pb``'s NLP), else built and stored.
    Sets ``pb.derivatives_from`` ('process', 'disk cache' or 'built')."""
    skey = structure_key(pb)
    key = ('derivatives', skey)
    if key in _SOLVERS:
        pb.derivatives_from = 'process'
        _note_code(pb, skey)
        return _SOLVERS[key]
    ti = pb.opti
    fresh = ca.Function('fg', [ti.x, ti.p], [ti.f, ti.g])
    cache, entry = SolverCache(), entry_key(structure_key(pb))
    fns = cache.load(entry, fresh, pb._parameters())
    pb.derivatives_from = 'disk cache' if fns else 'built'
    if fns is None:
        fns = NlpDerivatives(ti.x, ti.p, ti.f, ti.g, pb.blocks, log).functions()
        cache.store(entry, fns)
        enforce_budget(cache.directory, entry)      # the cache grew: oldest entries go
    else:
        touch(cache.path(entry))                    # last use, for the budget
    comp = load_compiled(cache.directory, entry, fns, pb._parameters())
    code = 'compiled' if comp else start_build(cache.directory, entry)
    _CODE[skey] = {'code': code, 'dir': cache.directory, 'entry': entry,
                   'checked': time.monotonic()}
    pb.derivatives_code = code
    _SOLVERS[key] = comp or fns
    return _SOLVERS[key]


def _note_code(pb, skey) -> None:
    """``pb.derivatives_code``: how this process runs the structure's derivatives."""
    pb.derivatives_code = _CODE.get(skey, {}).get('code', 'off')


def forget_solvers() -> None:
    """Drop this process's solvers and derivatives (the next set-up loads or builds them
    again, as a new process would; for benchmarks)."""
    _SOLVERS.clear()
    _CODE.clear()


def _compiled_arrived(pb, skey) -> bool:
    """Have this structure's compiled derivatives appeared since its solvers were built?
    (Then they replace the interpreted ones; looked for at most every LOOK_EVERY_S.)"""
    state = _CODE.get(skey)
    if state is None or state['code'] != 'compiling' or \
            time.monotonic() - state['checked'] < LOOK_EVERY_S:
        return False
    state['checked'] = time.monotonic()
    fns = _SOLVERS[('derivatives', skey)]
    comp = load_compiled(state['dir'], state['entry'], fns, pb._parameters())
    if comp is None:
        # still compiling, or the compiler process ended without a library (failed or
        # killed): start_build says which, and starts it again after a kill
        state['code'] = start_build(state['dir'], state['entry'])
        return False
    _SOLVERS[('derivatives', skey)] = comp
    state['code'] = 'compiled'
    return True


def derivatives_note(pb) -> str:
    """Where ``pb``'s derivatives came from and how they run, for a log line."""
    code = getattr(pb, 'derivatives_code', 'off')
    how = {'compiled': 'compiled C', 'compiling': 'interpreted, C compiling in the background',
           'failed': 'interpreted (the C compile failed: see the cache folder)'}
    return f'{pb.derivatives_from}, {how.get(code, "interpreted")}'


def solver_for(pb, warm: bool, log=None):
    """(nlpsol Function, IterationCallback) for ``pb``'s structure, cold or warm start;
    ``log(str)`` gets progress lines while derivatives are built."""
    skey = structure_key(pb)
    key = (skey, warm)
    if pb.opt.derivatives == 'blocks' and _compiled_arrived(pb, skey):
        for kind in (False, True, 'primal'):       # rebuilt on the compiled derivatives
            _SOLVERS.pop((skey, kind), None)
    if key in _SOLVERS:
        _note_code(pb, skey)
        return _SOLVERS[key]
    keep_freed_memory()                  # MUMPS re-allocates its workspace every iteration
    ti = pb.opti
    cb = IterationCallback(ti.nx, ti.ng, ti.np)
    opts = {'print_time': False, 'ipopt': ipopt_options(pb.opt, warm),
            'iteration_callback': cb}
    if pb.opt.derivatives == 'casadi':
        # CasADi differentiates the whole SX-expanded NLP (the reference path)
        nlp = {'x': ti.x, 'p': ti.p, 'f': ti.f, 'g': ti.g}
        twin = _SOLVERS.get((key[0], not warm)) if warm != 'primal' else None
        if twin is not None:
            # the same NLP with other IPOPT options: reuse its derivative functions
            for name, fn in (('hess_lag', 'nlp_hess_l'), ('jac_g', 'nlp_jac_g'),
                             ('grad_f', 'nlp_grad_f')):
                opts[name] = twin[0].get_function(fn)
        solver = ca.nlpsol('toe_step', 'ipopt', nlp, dict(opts, expand=True))
        pb.derivatives_from = 'casadi'
    elif pb.opt.derivatives == 'blocks':
        fns = derivative_functions(pb, log)
        opts.update(grad_f=fns['grad_f'], jac_g=fns['jac_g'], hess_lag=fns['hess_lag'])
        solver = ca.nlpsol('toe_step', 'ipopt', fns['nlp'], opts)
    else:
        raise ValueError(f"derivatives must be 'blocks' or 'casadi', got "
                         f"{pb.opt.derivatives!r}")
    _SOLVERS[key] = (solver, cb)
    return _SOLVERS[key]
