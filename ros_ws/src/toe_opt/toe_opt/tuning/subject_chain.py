"""Spring curves of many bodies, each warm from a similar body's curve.

A chain is a list of subjects solved one after another in one process, with one Runner
(the solvers are built once; only the body changes). The run starts with the shipped
reference's own body (1.83 m / 80 kg, not a subject): its full curve on the default grid.
The first subject (the pivot) gets the full multi-start curve of
:func:`.spring_curve.compute_curve` plus a start from each of those points; every other
body starts each stiffness from the latest verified solution along its chain at that
stiffness (the previous body's, or the one before it where that did not verify, or the
latest converged one where none verified; scaled to the new body by ``warm_start``: lengths
with height, time with sqrt(height)), then continues up and down its own springs from those,
as the full curve's continuation chains do from the reference; the lowest verified cost is
kept. The shipped reference is a start only where the chain has no converged solution at
that stiffness yet: tried as a fallback on every
unverified point, it verified 1 of the 12 that finished, in 560 s of CPU (README). The locked toe
starts from the chain's locked solution; k* from the chain's k*, and from this body's best
spring where a continuation found a lower basin there.

Subjects are (id, height m, mass kg); stiffness k in N m/rad.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from ..collocation.transcription import SolveOptions
from ..model.anthropometry import Anthropometry
from ..solutions.reference import load_reference
from ..solutions.solution import StepSolution
from .curve_result import AGREE_TOL, CurvePoint, SpringCurve, curve_json, nm_per_deg_label
from .curve_solves import Log, Runner, process_runner
from .spring_curve import DEFAULT_GRID_NM_PER_DEG, _free_optimum, _grid_rad, compute_curve

Subject = tuple          # (subject id, height m, mass kg)
# chains per run, whatever the number of solver processes: the chains decide which optima
# are found (one chain of the 19 bodies ended at other optima than two chains at 58 of the
# 120 points, 54 of them higher), so a run's result must not depend on the machine's cores
CHAINS = 2
REFERENCE_BODY = (1.83, 80.0)   # height m, mass kg of the shipped references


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


@dataclass
class Seeds:
    """The latest verified solution along a chain at each stiffness [N m/rad] (inf: the
    locked toe), and of k*: a body whose point did not verify leaves the one before it.
    ``unverified``: at a stiffness where the chain has no verified solution (the free hinge
    since the joint checks), its latest converged one: a start only, never a result (from
    the shipped reference instead, the free hinge took 90-232 s at three bodies)."""
    by_k: dict = field(default_factory=dict)
    optimum: StepSolution | None = None
    unverified: dict = field(default_factory=dict)

    def update(self, curve: SpringCurve) -> None:
        self.by_k.update({p.k_nm_per_rad: p.best for p in curve.points if p.best is not None})
        self.unverified.update({p.k_nm_per_rad: p.best_converged for p in curve.points
                                if p.best is None and p.best_converged is not None})
        o = curve.optimum
        if o is not None and o.verified and o.solution is not None:
            self.optimum = o.solution

    def start(self, k: float) -> StepSolution | None:
        """The seed at stiffness ``k`` [N m/rad]: verified first, else converged, else None."""
        return self.by_k.get(k, self.unverified.get(k))


def neighbour_curve(run: Runner, params: Anthropometry, ks: list[float],
                    seeds: Seeds) -> SpringCurve:
    """The curve of ``params`` at the stiffnesses ``ks`` [N m/rad], from another body's
    solutions. Starts per spring: the seed at that stiffness ('neighbour': ``Seeds.start``;
    the shipped reference where the chain has none), then this body's own continuation up
    and down the springs from those ('continuation-up', 'continuation-down', each warm from
    the adjacent spring's best verified solution so far; not down into k = 0); the lowest
    verified cost is kept. k* is solved from the seed's k*, and from this body's best spring
    where a continuation found a lower basin there than the neighbour start."""
    t0 = time.perf_counter()
    run.set_subject(params)
    points = [CurvePoint(k) for k in ks]
    for p in points:
        seed = seeds.start(p.k_nm_per_rad)
        if seed is not None:
            p.consider(*run.solve(p.k_nm_per_rad, 'neighbour', seed))
        else:
            p.consider(*run.solve(p.k_nm_per_rad, 'reference', load_reference('7link')
                                  if math.isinf(p.k_nm_per_rad) else run.ref))
    finite = [p for p in points if math.isfinite(p.k_nm_per_rad)]
    for kind, chain in (('continuation-up', finite), ('continuation-down', finite[::-1])):
        for prev, p in zip(chain, chain[1:]):
            # not down into the free hinge (k = 0), a gait of its own: from a spring's
            # solution none of 18 such starts in the chains verified (100-300 iterations)
            if prev.best is not None and not (kind == 'continuation-down' and
                                              p.k_nm_per_rad == 0):
                p.consider(*run.solve(p.k_nm_per_rad, kind, prev.best))
    curve = SpringCurve(params, points, None)
    best = curve.argmin(springs_only=True)
    starts = [] if seeds.optimum is None else [('free from neighbour', seeds.optimum)]
    # from this body's best spring only where a continuation found a new basin there (its
    # cost below the neighbour start's by more than AGREE_TOL); else the neighbour's k* came
    # from that basin already (the same k* cost within 1e-4 in all 17 such subjects, tried)
    if best is not None and (not starts or _new_basin(best)):
        starts.append((f'free from {nm_per_deg_label(best.k_nm_per_deg)}', best.best))
    curve.optimum = _free_optimum(run, curve, seeds=starts)
    curve.wall_time_s = time.perf_counter() - t0
    return curve


def _new_basin(point: CurvePoint) -> bool:
    """``point``'s best verified cost is below its neighbour start's by more than
    AGREE_TOL (or the neighbour start did not verify)."""
    nb = [st for st in point.starts if st.kind == 'neighbour' and st.converged and st.verified]
    return not nb or point.cost < nb[0].cost - AGREE_TOL


def chain_task(args) -> list[dict]:
    """Solve one chain, in this process: ``args`` = (chain, options, the pivot's curve). Returns
    each subject's curve JSON (with ``subject``), in chain order. Each solve's line is
    printed as it ends, prefixed with the subject, and a line when a subject is done."""
    chain, options, pivot = args
    ks = [p.k_nm_per_rad for p in pivot.points]
    seeds = Seeds()
    seeds.update(pivot)
    out = []
    for subj, height, mass in chain:
        params = Anthropometry.from_subject(height, mass, '9link')
        run = process_runner(params, options, lambda s, n=subj: print(f'  S{n}: {s.strip()}',
                                                                 flush=True))
        curve = neighbour_curve(run, params, ks, seeds)
        seeds.update(curve)
        out.append({**curve_json(curve), 'subject': subj})
        print(f'  S{subj}: done in {curve.wall_time_s:.0f} s', flush=True)
    return out


def subject_curves(subjects: list[Subject], grid_nm_per_deg, starts: int,
                   options: SolveOptions, workers: int = 1, log: Log = print) -> dict[int, dict]:
    """Curve JSON per subject id: the pivot's full ``starts``-start curve (its pieces in
    ``workers`` processes), then :data:`CHAINS` chains from it, side by side in up to
    ``workers`` processes (the same result with any number)."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor
    _grid_rad(grid_nm_per_deg)                           # bad values fail before solving
    subj, height, mass = pivot = pivot_of(subjects)
    p0 = Anthropometry.from_subject(height, mass, '9link')
    # the shipped reference's own body first: its full curve on the default grid (the finer
    # steps of its up chain reach optima the five springs' chain does not), each of its
    # points one more start for the pivot
    rh, rm = REFERENCE_BODY
    log(f'  reference body ({rh:.2f} m / {rm:.1f} kg): full {starts}-start curve')
    rlog = (lambda s: log(f'  ref: {s.strip()}'))
    pr = Anthropometry.from_subject(rh, rm, '9link')
    run = process_runner(pr, options, rlog) if workers <= 1 else None
    root = compute_curve(pr, DEFAULT_GRID_NM_PER_DEG, starts, options, workers=workers,
                         log=rlog, runner=run, log_prefix='  ref: ')
    log(f'  reference body: done in {root.wall_time_s:.0f} s')
    log(f'  S{subj} (pivot, {height:.2f} m / {mass:.1f} kg): full {starts}-start curve and '
        f"the reference body's points")
    plog = (lambda s: log(f'  S{subj}: {s.strip()}'))
    if run is not None:
        run = process_runner(p0, options, plog)        # the same solvers, set to the pivot
    seed = compute_curve(p0, grid_nm_per_deg, starts, options, workers=workers, log=plog,
                         runner=run, log_prefix=f'  S{subj}: ',
                         seeds={p.k_nm_per_rad: p.best for p in root.points})
    docs = {subj: {**curve_json(seed), 'subject': subj}}
    log(f'  S{subj}: done in {seed.wall_time_s:.0f} s')
    tasks = [(c, options, seed) for c in chains(subjects, pivot, CHAINS)]
    if min(workers, len(tasks)) > 1:
        with ProcessPoolExecutor(min(workers, len(tasks)),
                                 mp_context=mp.get_context('spawn')) as pool:
            results = list(pool.map(chain_task, tasks))
    else:
        results = [chain_task(t) for t in tasks]
    for part in results:
        docs.update({d['subject']: d for d in part})
    return docs
