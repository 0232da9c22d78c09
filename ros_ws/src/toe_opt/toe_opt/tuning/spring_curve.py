"""J(k): the optimal effort of a step as a function of a passive toe spring, and k*.

For each finite stiffness k of a grid (N m/rad) the 9-link passive-toe NLP
(:mod:`toe_opt.model.toe_models`) is solved from several starts, because the landscape has several
local optima:

1. continuation upward in k from the softest spring (each k warm from the previous k's
   converged solution, verified or not; the first from the shipped passive-toe reference),
2. continuation downward from the stiffest finite spring (started the same way),
3. the shipped passive-toe reference at every k (made by ``scripts/make_reference.py --toe
   passive`` from the actuated reference, itself made from the generic guess),
4. the generic interpolation guess (cold; slow on the 9-link walker).

Without a shipped passive reference, the free-k solve from the actuated reference replaces
it (IPOPT needs a few hundred iterations: the actuated toe torques are not a spring's).

``starts = n`` uses the first n. ``seeds`` (k -> a solution, e.g. another body's curve)
adds a 'neighbour' start at each of its stiffnesses. A point none of whose starts passes
verification keeps
``verified: false`` and no cost (its best unverified start is in ``start_costs``). The
locked toe (``inf``) is the rigid foot: it is solved with
the 7-link walker (same foot mass and length, see toe_models), from its shipped reference
(and the interpolation guess with 4 starts); continuation does not apply across models. A point keeps the lowest cost among its converged *and
verified* starts (toe_opt.verification.verify) and counts the starts that reached it within
``AGREE_TOL``. The free-k optimum k* is then solved with k a decision variable, warm from the
best grid points, and checked against the spring part of the curve: it must not cost more
than the lowest finite-k point and must lie next to it; otherwise the result says so. The
locked toe is compared separately: it is not the k -> infinity limit of the 9-link spring
model, whose fixed contact sequence makes the foot roll over the toe joint with the toe flat
(RHO to RTJO), which a stiff spring resists, while the rigid foot pivots on its tip.
"""
from __future__ import annotations

import math
from ..collocation.transcription import SolveOptions
from ..model.anthropometry import Anthropometry
from ..model.stiffness import DEG
from .curve_result import (AGREE_TOL, TESTED_NM_PER_DEG, CurvePoint, Optimum, SpringCurve,
                           Start, curve_json, nearest_tested, nm_per_deg_label, predictions)
from .curve_solves import Log, Runner, pool_task, solve_task

__all__ = ['DEFAULT_GRID_NM_PER_DEG', 'TESTED_NM_PER_DEG', 'START_KINDS', 'compute_curve',
           'curve_json', 'nearest_tested', 'nm_per_deg_label', 'predictions', 'CurvePoint',
           'Optimum', 'SpringCurve', 'Start']

DEFAULT_GRID_NM_PER_DEG = (0.0, 0.1, 0.25, 0.56, 0.75, 0.98, 1.25, 1.4, 2.0, 3.0, 5.0, math.inf)
START_KINDS = ('continuation-up', 'continuation-down', 'reference', 'interpolation')
# per solve: a start that needs more is reported as not converged (the other starts go on).
# An iteration cap, not a wall-clock one: the 0 Nm/deg continuation-down start needs 463
# iterations (45-51 s here), so a 60 s limit decided its verdict by the machine's speed
MAX_ITER = 500

def _grid_rad(grid_nm_per_deg, include_tested: bool = True) -> list[float]:
    ks = sorted({float(k) for k in grid_nm_per_deg}
                | (set(TESTED_NM_PER_DEG) if include_tested else set()))
    if any(not (k >= 0) for k in ks):
        raise ValueError('stiffness grid values must be >= 0 (or inf)')
    return [k / DEG for k in ks]


def compute_curve(params: Anthropometry, grid_nm_per_deg=DEFAULT_GRID_NM_PER_DEG,
                  starts: int = 3, options: SolveOptions | None = None,
                  log: Log = print, include_tested: bool = True,
                  workers: int = 1, runner: Runner | None = None,
                  log_prefix: str = '', seeds: dict | None = None) -> SpringCurve:
    """J(k) over the grid (with the five tested springs unless ``include_tested`` is False)
    and k*. ``workers`` > 1 runs the independent pieces (the two continuation chains, each
    spring's reference start, the locked toe, then the two free-k solves) in that many solver
    processes; every piece is the same sequence of solves as in one process, so the curve is
    the same. ``runner``: solve in this process with it instead of building one (set to
    ``params`` here: it may last have solved another body). ``log_prefix`` starts the pool
    processes' lines. ``seeds``: k [N m/rad] -> StepSolution, one more start at each of
    those grid stiffnesses."""
    import time
    t0 = time.perf_counter()
    if not 1 <= starts <= len(START_KINDS):
        raise ValueError(f'starts must be 1..{len(START_KINDS)}')
    opt = options or SolveOptions(max_iter=MAX_ITER)
    opt.toe = 'passive'
    run = runner or Runner(params, opt, log)
    if runner is not None:
        run.set_subject(params)          # cheap; it may last have solved another body
    ks = _grid_rad(grid_nm_per_deg, include_tested)
    finite = [k for k in ks if math.isfinite(k)]
    points = {k: CurvePoint(k) for k in ks}
    chain_seed = run.ref
    if run.ref.toe_model != 'passive':
        st, sol = run.solve(None, 'chain seed', run.ref)
        chain_seed = sol if st.converged and st.verified else run.ref
    tasks = [('chain', kind, order) for kind, order in
             [('continuation-up', finite), ('continuation-down', finite[::-1])][:starts]]
    # a chain's first point already started from the reference: not solved twice
    chain_starts = set()
    if chain_seed is run.ref:
        chain_starts = {finite[0], finite[-1]} if starts >= 2 else {finite[0]}
    for kind in START_KINDS[2:starts]:
        ks_kind = [k for k in finite if not (kind == 'reference' and k in chain_starts)]
        # in a pool one piece per spring: a process that finishes its chain early takes
        # them one by one, so both chains' ends are not waited for by idle processes. The
        # stiffest first: the shipped passive reference is a soft spring's optimum, so they
        # take the most iterations from it (72-85 at 1.4-3 Nm/deg, 11-48 below) and the
        # short ones fill the end (longest piece first)
        tasks += [('starts', kind, part) for part in
                  ([[k] for k in ks_kind[::-1]] if workers > 1 else [ks_kind]) if part]
    seeded = [(k, sol) for k, sol in (seeds or {}).items() if k in points and sol is not None]
    tasks += [('seeded', 'neighbour', part) for part in
              ([[item] for item in seeded] if workers > 1 else [seeded]) if part]
    if math.inf in points:
        tasks.append(('locked', ('reference', 'interpolation')[:1 if starts < 4 else 2]))
    pool = None
    if workers > 1:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor
        log(f'  {len(tasks)} independent pieces in {workers} solver processes')
        pool = ProcessPoolExecutor(workers, mp_context=mp.get_context('spawn'))
    try:
        if pool is not None:
            results = list(pool.map(pool_task, [(params, opt, t, chain_seed, log_prefix)
                                                 for t in tasks]))
        else:
            results = [solve_task(run, t, chain_seed) for t in tasks]
        for res in results:
            for k, st, sol in res:
                points[k].consider(st, sol)
        curve = SpringCurve(params, [points[k] for k in ks], None)
        curve.optimum = _free_optimum(run, curve, pool, (params, opt), log_prefix=log_prefix)
    finally:
        if pool is not None:
            pool.shutdown()
    curve.wall_time_s = time.perf_counter() - t0
    return curve


def _free_optimum(run: Runner, curve: SpringCurve, pool=None, setup=None,
                  seeds=None, log_prefix: str = '') -> Optimum:
    """k free, warm from the two best finite-k points (in ``pool``'s processes side by side
    when given), or from ``seeds`` [(kind, StepSolution)]; checked against the curve."""
    finite = sorted([p for p in curve.points if p.best is not None
                     and math.isfinite(p.k_nm_per_rad)], key=lambda p: p.cost)
    tasks = [('free', kind, sol) for kind, sol in seeds] if seeds is not None else \
        [('free', f'free from {nm_per_deg_label(p.k_nm_per_deg)}', p.best) for p in finite[:2]]
    if pool is not None:
        solved = list(pool.map(pool_task, [(*setup, t, None, log_prefix) for t in tasks]))
    else:
        solved = [solve_task(run, t, None) for t in tasks]
    best = None
    for (_, st, sol), in solved:
        if st.converged and st.verified and (best is None or st.cost < best.stats['cost']):
            best = sol
    arg = curve.argmin(springs_only=True)
    if best is None:
        k_arg = math.nan if arg is None else arg.k_nm_per_rad
        return Optimum(k_arg, math.nan if arg is None else arg.cost, False, False,
                       'no verified free-k solve; the curve argmin is reported instead')
    k_star, J_star = float(best.traj.stiffness[0]), best.stats['cost']
    if arg is None:
        return Optimum(k_star, J_star, True, False, 'no verified grid point to compare with',
                       best)
    ks = [p.k_nm_per_rad for p in curve.points]
    i = ks.index(arg.k_nm_per_rad)
    lo, hi = ks[max(i - 1, 0)], ks[min(i + 1, len(ks) - 1)]
    if J_star > arg.cost + AGREE_TOL:
        return Optimum(k_star, J_star, True, False,
                       f'free-k solve stopped in a worse basin (cost {J_star:.4f} at '
                       f'{k_star * DEG:.3f} Nm/deg); the lowest spring point costs '
                       f'{arg.cost:.4f} at {nm_per_deg_label(arg.k_nm_per_deg)} Nm/deg', best)
    if not lo - 1e-9 <= k_star <= hi + 1e-9:
        return Optimum(k_star, J_star, True, False,
                       f'k* = {k_star * DEG:.3f} Nm/deg is not next to the lowest spring point '
                       f'{nm_per_deg_label(arg.k_nm_per_deg)} Nm/deg', best)
    return Optimum(k_star, J_star, True, True,
                   f'k* lies between the grid neighbours of the lowest spring point '
                   f'({nm_per_deg_label(lo * DEG)}..{nm_per_deg_label(hi * DEG)} Nm/deg) and '
                   f'costs no more than it', best)
