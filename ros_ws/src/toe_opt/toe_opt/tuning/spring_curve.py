"""J(k): the optimal effort of a step as a function of a passive toe spring, and k*.

For each finite stiffness k of a grid (N m/rad) the 9-link passive-toe NLP
(:mod:`toe_opt.model.toe_models`) is solved from several starts, because the landscape has several
local optima:

1. continuation upward in k from the softest spring (each k warm from the previous k's
   verified solution; the first from the shipped passive-toe reference),
2. continuation downward from the stiffest finite spring (started the same way),
3. the shipped passive-toe reference at every k (made by ``scripts/make_reference.py --toe
   passive`` from the actuated reference, itself made from the generic guess),
4. the generic interpolation guess (cold; slow on the 9-link walker).

Without a shipped passive reference, the free-k solve from the actuated reference replaces
it (IPOPT needs a few hundred iterations: the actuated toe torques are not a spring's).

``starts = n`` uses the first n. A point none of whose starts passes verification keeps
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
from typing import Callable

from ..collocation.transcription import SolveOptions, StepProblem
from ..model.anthropometry import Anthropometry
from ..model.stiffness import DEG
from ..solutions.reference import load_reference
from ..solutions.solution import StepSolution
from ..verification.checks import verification_note
from .curve_result import (AGREE_TOL, TESTED_NM_PER_DEG, CurvePoint, Optimum, SpringCurve,
                           Start, curve_json, nearest_tested, nm_per_deg_label, predictions)

__all__ = ['DEFAULT_GRID_NM_PER_DEG', 'TESTED_NM_PER_DEG', 'START_KINDS', 'compute_curve',
           'curve_json', 'nearest_tested', 'nm_per_deg_label', 'predictions', 'CurvePoint',
           'Optimum', 'SpringCurve', 'Start']

DEFAULT_GRID_NM_PER_DEG = (0.0, 0.1, 0.25, 0.56, 0.75, 0.98, 1.25, 1.4, 2.0, 3.0, 5.0, math.inf)
START_KINDS = ('continuation-up', 'continuation-down', 'reference', 'interpolation')
# per solve: a start that needs more is reported as not converged (the other starts go on)
MAX_ITER = 500
MAX_WALL_TIME_S = 60.0
HEARTBEAT_S = 8.0              # a long solve logs its progress this often

Log = Callable[[str], None]


class _Runner:
    """The passive-toe 9-link StepProblem, the 7-link one for the locked toe, and the solves
    of the curve."""

    def __init__(self, params: Anthropometry, options: SolveOptions, log: Log):
        self.pb = StepProblem(params, options)
        self.params, self.log = params, log
        t = self.pb.prepare(False, log)
        log(f'  solver ready in {t:.1f} s (derivatives: {self.pb.derivatives_from})')
        self.ref = load_reference(params.model, 'passive') or load_reference(params.model)
        self.options = options
        self._rigid: StepProblem | None = None

    def rigid(self) -> StepProblem:
        """The 7-link (rigid foot = locked toe) problem for the same subject."""
        if self._rigid is None:
            from dataclasses import replace
            p7 = Anthropometry.from_subject(self.params.height_m, self.params.mass_kg, '7link')
            self._rigid = StepProblem(p7, replace(self.options, toe='actuated'))
        return self._rigid

    def solve(self, k: float | None, kind: str, seed: StepSolution | None):
        """k [N m/rad] (None: free, inf: locked = 7-link); seed: warm start (None:
        interpolation guess)."""
        if k is not None and math.isinf(k):
            return self._solve_locked(kind, seed)
        pb = self.pb
        # a primal-dual warm start only from another spring's solution (from the actuated
        # reference the seed is far from this optimum and the small-barrier solver crawls)
        near = seed is not None and seed.toe_model == 'passive'
        pb.fix_stiffness(k)
        if seed is None:
            pb.interpolation_guess()
        else:
            pb.warm_start(seed.traj, seed.params, dual=near)
        traj, stats = pb.solve(self._heartbeat(k, kind))
        return self._report(pb, traj, stats, k, kind)

    def _heartbeat(self, k, kind):
        """IPOPT callback: a progress line when a solve has run HEARTBEAT_S since the last."""
        import time
        last = [time.monotonic()]
        ks = 'free' if k is None else f'{nm_per_deg_label(k * DEG)} Nm/deg'

        def beat(it, cost, inf):
            now = time.monotonic()
            if now - last[0] >= HEARTBEAT_S:
                last[0] = now
                self.log(f'    ... k {ks} {kind}: iteration {it}, cost {cost:.4f}, '
                         f'infeasibility {inf:.1e}')
        return beat

    def _solve_locked(self, kind: str, seed: StepSolution | None):
        pb = self.rigid()
        if seed is None:
            pb.interpolation_guess()
        else:
            pb.warm_start(seed.traj, seed.params)
        traj, stats = pb.solve(self._heartbeat(math.inf, kind))
        return self._report(pb, traj, stats, math.inf, kind)

    def _report(self, pb, traj, stats, k, kind):
        sol = StepSolution.from_problem(pb, traj, stats)
        st = Start(kind, stats['cost'], stats['success'], bool(sol.verified),
                   stats['iterations'], stats['solve_time_s'])
        ks = 'free' if k is None else f'{nm_per_deg_label(k * DEG)} Nm/deg'
        kk = '' if k is not None or traj.stiffness is None else \
            f' -> k {traj.stiffness[0] * DEG:.3f} Nm/deg'
        self.log(f'  k {ks:<14} {kind:<18} {stats["status"]:<26} {stats["iterations"]:4d} it '
                 f'{stats["solve_time_s"]:6.1f} s  cost {stats["cost"]:.4f}{kk}  '
                 f'{verification_note(sol.verification)[1]}')
        return st, sol


def _grid_rad(grid_nm_per_deg, include_tested: bool = True) -> list[float]:
    ks = sorted({float(k) for k in grid_nm_per_deg}
                | (set(TESTED_NM_PER_DEG) if include_tested else set()))
    if any(not (k >= 0) for k in ks):
        raise ValueError('stiffness grid values must be >= 0 (or inf)')
    return [k / DEG for k in ks]


def _solve_task(run: _Runner, task: tuple, chain_seed) -> list:
    """One independent piece of the curve: ('chain', kind, ks) solves ks in order, each
    warm from the last verified one; ('starts', kind, ks) solves each k from the reference
    (or cold); ('locked', kinds) the 7-link locked toe. Returns [(k, Start, StepSolution)]."""
    out = []
    if task[0] == 'chain':
        seed = chain_seed
        for k in task[2]:
            st, sol = run.solve(k, task[1], seed)
            out.append((k, st, sol))
            if st.converged and st.verified:
                seed = sol
    elif task[0] == 'starts':
        for k in task[2]:
            st, sol = run.solve(k, task[1], run.ref if task[1] == 'reference' else None)
            out.append((k, st, sol))
    else:
        for kind in task[1]:
            st, sol = run.solve(math.inf, kind, load_reference('7link')
                                if kind == 'reference' else None)
            out.append((math.inf, st, sol))
    return out


_WORKER_RUNNER: dict = {}


def _pool_task(args) -> list:
    """A task in a pool process; the process keeps its _Runner (and solvers) between tasks.
    Log lines go to this process's stdout."""
    params, options, task, chain_seed = args
    key = (params.height_m, params.mass_kg, repr(options))
    run = _WORKER_RUNNER.get(key)
    if run is None:
        run = _WORKER_RUNNER[key] = _Runner(params, options, lambda s: print(s, flush=True))
    return _solve_task(run, task, chain_seed)


def compute_curve(params: Anthropometry, grid_nm_per_deg=DEFAULT_GRID_NM_PER_DEG,
                  starts: int = 3, options: SolveOptions | None = None,
                  log: Log = print, include_tested: bool = True,
                  workers: int = 1) -> SpringCurve:
    """J(k) over the grid (with the five tested springs unless ``include_tested`` is False)
    and k*. ``workers`` > 1 runs the independent pieces (the two continuation chains, the
    reference starts, the locked toe) in that many solver processes; every piece is the same
    sequence of solves as in one process, so the curve is the same."""
    import time
    t0 = time.perf_counter()
    if not 1 <= starts <= len(START_KINDS):
        raise ValueError(f'starts must be 1..{len(START_KINDS)}')
    opt = options or SolveOptions(max_iter=MAX_ITER, max_wall_time_s=MAX_WALL_TIME_S)
    opt.toe = 'passive'
    run = _Runner(params, opt, log)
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
        half = (len(ks_kind) + 1) // 2 if workers > 1 else len(ks_kind)
        tasks += [('starts', kind, part) for part in (ks_kind[:half], ks_kind[half:]) if part]
    if math.inf in points:
        tasks.append(('locked', ('reference', 'interpolation')[:1 if starts < 4 else 2]))
    if workers > 1:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor
        log(f'  {len(tasks)} independent pieces in {workers} solver processes')
        with ProcessPoolExecutor(workers, mp_context=mp.get_context('spawn')) as pool:
            results = list(pool.map(_pool_task, [(params, opt, t, chain_seed) for t in tasks]))
    else:
        results = [_solve_task(run, t, chain_seed) for t in tasks]
    for res in results:
        for k, st, sol in res:
            points[k].consider(st, sol)
    curve = SpringCurve(params, [points[k] for k in ks], None)
    curve.optimum = _free_optimum(run, curve)
    curve.wall_time_s = time.perf_counter() - t0
    return curve


def _free_optimum(run: _Runner, curve: SpringCurve) -> Optimum:
    """k free, warm from the two best finite-k points; checked against the curve."""
    finite = sorted([p for p in curve.points if p.best is not None
                     and math.isfinite(p.k_nm_per_rad)], key=lambda p: p.cost)
    best = None
    for p in finite[:2]:
        st, sol = run.solve(None, f'free from {nm_per_deg_label(p.k_nm_per_deg)}', p.best)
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
