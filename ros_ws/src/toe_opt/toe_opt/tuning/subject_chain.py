"""Spring curves of many bodies, each warm from a similar body's curve.

A chain is a list of subjects solved one after another in one process, with one Runner
(the solvers are built once; only the body changes). The first body of the whole run (the
pivot) gets the full multi-start curve of :func:`.spring_curve.compute_curve`; every other
body starts each stiffness from the best verified solution of the previous body in its chain
at the same stiffness (scaled to the new body by ``warm_start``: lengths with height, time
with sqrt(height)). Only where that start does not verify are the fallbacks solved, in this
order: this body's nearest verified spring (continuation), then the shipped reference. The
locked toe starts from the previous body's locked solution, k* from the previous body's k*.

Subjects are (id, height m, mass kg); stiffness k in N m/rad.
"""
from __future__ import annotations

import math
import time

from ..collocation.transcription import SolveOptions
from ..model.anthropometry import Anthropometry
from ..solutions.reference import load_reference
from .curve_result import AGREE_TOL, CurvePoint, SpringCurve, curve_json
from .curve_solves import Log, Runner
from .spring_curve import _free_optimum, _grid_rad, compute_curve

Subject = tuple          # (subject id, height m, mass kg)


def chains(subjects: list[Subject], pivot: Subject, n: int) -> list[list[Subject]]:
    """The subjects other than ``pivot``, by height (then mass) from the pivot's outwards,
    dealt into ``n`` chains: each chain's next body is the nearest not yet dealt to it, so
    neighbours in a chain differ by about ``n`` places in the order."""
    rest = sorted((s for s in subjects if s != pivot),
                  key=lambda s: (abs(s[1] - pivot[1]), abs(s[2] - pivot[2]), s[0]))
    return [c for c in (rest[j::n] for j in range(max(1, n))) if c]


def pivot_of(subjects: list[Subject], height_m: float = 1.83,
             mass_kg: float = 80.0) -> Subject:
    """The subject nearest the shipped reference's body (relative height, then mass)."""
    return min(subjects, key=lambda s: (abs(s[1] / height_m - 1.0), abs(s[2] / mass_kg - 1.0),
                                        s[0]))


def neighbour_curve(run: Runner, params: Anthropometry, previous: SpringCurve) -> SpringCurve:
    """The curve of ``params`` over the stiffnesses of ``previous`` (another body's curve),
    each point warm from ``previous``'s best verified solution at that stiffness."""
    t0 = time.perf_counter()
    run.set_subject(params)
    points = [CurvePoint(p.k_nm_per_rad) for p in previous.points]
    for p, q in zip(points, previous.points):
        if q.best is not None:
            p.consider(*run.solve(p.k_nm_per_rad, 'neighbour', q.best))
    for p in points:                     # fallbacks, only where the neighbour start failed
        if p.best is not None:
            continue
        if math.isinf(p.k_nm_per_rad):
            p.consider(*run.solve(math.inf, 'reference', load_reference('7link')))
            continue
        own = [o for o in points if o.best is not None and math.isfinite(o.k_nm_per_rad)]
        if own:
            near = min(own, key=lambda o: abs(o.k_nm_per_rad - p.k_nm_per_rad))
            p.consider(*run.solve(p.k_nm_per_rad, 'continuation', near.best))
        if p.best is None:
            p.consider(*run.solve(p.k_nm_per_rad, 'reference', run.ref))
    curve = SpringCurve(params, points, None)
    o = previous.optimum
    curve.optimum = None
    if o is not None and o.verified and o.solution is not None:
        curve.optimum = _free_optimum(run, curve, seeds=[('free from neighbour', o.solution)])
    if not _settled(curve):
        curve.optimum = _free_optimum(run, curve)
    curve.wall_time_s = time.perf_counter() - t0
    return curve


def _settled(curve: SpringCurve) -> bool:
    """The free-k solve verified and costs no more than the curve's lowest spring point
    (where it lies against the grid is a finding, not a failed start)."""
    o, arg = curve.optimum, curve.argmin(springs_only=True)
    return o is not None and o.verified and (arg is None or o.cost <= arg.cost + AGREE_TOL)


_RUNNER: dict = {}


def _runner(params: Anthropometry, options: SolveOptions, log: Log) -> Runner:
    """This process's Runner for ``options`` (built once; the body is set per curve)."""
    key = repr(options)
    if key not in _RUNNER:
        _RUNNER[key] = Runner(params, options, log)
    run = _RUNNER[key]
    run.log = log
    return run


def chain_task(args) -> list[dict]:
    """Solve one chain, in this process: ``args`` = (chain, options, seed curve). Returns
    each subject's curve JSON (with ``subject``), in chain order. Each solve's line is
    printed as it ends, prefixed with the subject, and a line when a subject is done."""
    chain, options, previous = args
    out = []
    for subj, height, mass in chain:
        params = Anthropometry.from_subject(height, mass, '9link')
        run = _runner(params, options, lambda s, n=subj: print(f'  S{n}: {s.strip()}',
                                                                 flush=True))
        previous = neighbour_curve(run, params, previous)
        out.append({**curve_json(previous), 'subject': subj})
        print(f'  S{subj}: done in {previous.wall_time_s:.0f} s', flush=True)
    return out


def subject_curves(subjects: list[Subject], grid_nm_per_deg, starts: int,
                   options: SolveOptions, workers: int = 1, log: Log = print) -> dict[int, dict]:
    """Curve JSON per subject id: the pivot's full ``starts``-start curve (its pieces in
    ``workers`` processes), then ``workers`` chains side by side from it."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor
    _grid_rad(grid_nm_per_deg)                           # bad values fail before solving
    subj, height, mass = pivot = pivot_of(subjects)
    p0 = Anthropometry.from_subject(height, mass, '9link')
    log(f'  S{subj} (pivot, {height:.2f} m / {mass:.1f} kg): full {starts}-start curve')
    plog = (lambda s: log(f'  S{subj}: {s.strip()}'))
    run = _runner(p0, options, plog) if workers <= 1 else None
    seed = compute_curve(p0, grid_nm_per_deg, starts, options, workers=workers, log=plog,
                         runner=run)
    docs = {subj: {**curve_json(seed), 'subject': subj}}
    log(f'  S{subj}: done in {seed.wall_time_s:.0f} s')
    tasks = [(c, options, seed) for c in chains(subjects, pivot, workers)]
    if len(tasks) > 1:
        with ProcessPoolExecutor(len(tasks), mp_context=mp.get_context('spawn')) as pool:
            results = list(pool.map(chain_task, tasks))
    else:
        results = [chain_task(t) for t in tasks]
    for part in results:
        docs.update({d['subject']: d for d in part})
    return docs
