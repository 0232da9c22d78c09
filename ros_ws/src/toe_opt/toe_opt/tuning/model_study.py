"""The model study: each formulation variant solved at the study's five conditions.

For every variant (:data:`VARIANTS`, each with its physical reason, written before any result)
and every admissible contact sequence the 9-link walker with a passive toe spring is solved at
0.98 Nm/deg (from the shipped passive reference), then by continuation at 1.4 and 0.56, then 0
Nm/deg, and the locked toe (k = inf: the toe joints held at 0 in the same walker, a new NLP
structure) warm from the stiffest spring. Per condition the lowest-cost *verified* sequence
wins; unverified points are kept with ``verified: false`` and no winner. The only inputs are
the body (height, mass; the foot geometry of ``Anthropometry``) and the walking speed.
Units: SI in the points (s, m, m/s), stiffness labels in Nm/deg for display.
"""
from __future__ import annotations

import time

from ..collocation.transcription import SolveOptions
from ..model.anthropometry import Anthropometry
from ..model.gait_domains import sequences_for
from ..model.toe_models import toe_locked
from ..model.walker import Walker
from ..solutions.gait_metrics import finite_or_none, gait_metrics
from ..solutions.reference import load_reference
from ..solutions.solution import StepSolution
from ..solutions.stance_curves import stance_curves
from ..verification.checks import verification_note
from .speed_ramp import speed_ramp
from .study_cache import StudyCache
from .variants import Variant
from .study_sequence import Log, StudySequence as _Sequence

CONDITIONS = ('0', '0.56', '0.98', '1.4', 'inf')
# solve order: each condition warm from the one named beside it (None: the reference)
ORDER = (('0.98', None), ('1.4', '0.98'), ('0.56', '0.98'), ('0', '0.56'), ('inf', '1.4'))
COLLAPSE_TOL_S = 1e-3        # a domain within this of its minimum duration is collapsed
BOUND_TOL = 1e-4

def collapsed_domains(sol: StepSolution) -> list[str]:
    o = sol.options
    low = o.get('min_domain_time_s', 0.0)
    return [n for n, T in zip(sol.domain_names, sol.traj.durations)
            if T <= (o.get('min_domain_times') or {}).get(n, low) + COLLAPSE_TOL_S]


def active_bounds(sol: StepSolution, walker) -> list[str]:
    """Non-physical bounds the step sits on (:meth:`StepSolution.active_bounds`: travel,
    step time, minimum domain durations, the mesh's acceleration limits)."""
    return sol.active_bounds(walker, BOUND_TOL)


def point_dict(condition: str, sol: StepSolution | None, tried: dict) -> dict:
    """One condition's point in the model-study JSON (``sol``: the winner, None if none)."""
    d = {'condition': condition, 'verified': sol is not None,
         'sequences_tried': tried}
    keys = ('stance_pct_gait_cycle', 'heel_off_pct_gait_cycle', 'stance_time_s',
            'step_length_m', 'speed_m_s', 'peak_toe_angle_deg')
    if sol is None:
        d.update(sequence=None, active_bounds=[], collapsed_domains=[], cost=None,
                 **{k: None for k in keys})
        return d
    w = Walker(sol.params)
    m = gait_metrics(sol, w)
    d.update(sequence=sol.sequence, domains=list(sol.domain_names),
             active_bounds=active_bounds(sol, w), collapsed_domains=collapsed_domains(sol),
             cost=float(sol.stats['cost']), **{k: finite_or_none(m.get(k)) for k in keys})
    if condition == 'inf':
        d['peak_toe_angle_deg'] = 0.0        # held at 0 by construction
    d['stance_curves_deg'] = {j: [round(float(v), 4) for v in y]
                              for j, y in stance_curves(sol).items()}
    return d


def _ok(sol: StepSolution | None) -> bool:
    """A result: converged *and* verified (an iterate cut off by the wall clock can pass the
    physics check without being an optimum)."""
    return sol is not None and bool(sol.stats['success']) and bool(sol.verified)


def _first(run: _Sequence, cond: str, target: float | None, seed: StepSolution,
           log: Log, same: bool = False) -> StepSolution:
    """The first condition of a sequence: from ``seed`` (``same``: the same NLP structure,
    a dual warm start; else cold or primal), for a speed-matched variant along a speed ramp
    from the seed's own speed, each later step warm from the one before."""
    if target is None or not run.variant.speed_matched:
        return run.solve(cond, target, seed, same)
    ramp = list(speed_ramp(seed, run.params, target))
    log(f'  {run.variant.name} {run.sequence} {cond}: speed ramp '
        f'{[round(v, 4) for v in ramp]} m/s')
    sol = seed
    for v in ramp:
        sol = run.solve(cond, v, sol, same)
        if not sol.stats['success']:
            break
        same = True
    return sol


def same_toe(cond: str, seed: StepSolution) -> bool:
    """Whether ``seed`` holds its toe as condition ``cond`` does (locked at ``inf``, a spring
    otherwise): the same NLP structure, so a dual warm start applies."""
    return (cond == 'inf') == toe_locked(seed.options)


def _cheapest_other(tried: dict[str, StepSolution], seq: str) -> StepSolution | None:
    """The cheapest converged, verified solution of another sequence at one condition."""
    ok = [x for s, x in tried.items() if s != seq and _ok(x)]
    return min(ok, key=lambda x: x.stats['cost']) if ok else None


def _nearest(cond: str, done: dict) -> str | None:
    """The solved condition next to ``cond`` in stiffness order (the stiffer one on a tie)."""
    i = CONDITIONS.index(cond)
    solved = [c for c in CONDITIONS if c in done]
    return min(solved, key=lambda c: (abs(CONDITIONS.index(c) - i), -CONDITIONS.index(c))) \
        if solved else None


def run_variant(params: Anthropometry, variant: Variant, speeds: dict[str, float],
                options: SolveOptions, log: Log, conditions=CONDITIONS,
                seeds: dict | None = None, solved: dict | None = None,
                mesh: str = 'equal-step', cache: StudyCache | None = None) -> list[dict]:
    """Points (CONDITIONS order) of one variant; ``speeds``: condition -> m/s (used only by
    speed-matched variants). Each sequence starts from its own shipped passive reference;
    one without one, or whose own start fails, from the cheapest converged, verified optimum
    an earlier sequence found at that condition, else the first one (a resequenced guess).
    ``seeds``: condition -> sequence -> a converged, verified solution of another variant at
    the same speed (e.g. the effort-only optimum for the work variant), used where this
    variant has no solved neighbour yet. ``solved``: filled the same way with this variant's
    converged, verified solutions. ``mesh``: :data:`~.study_sequence.MESHES`. ``cache``:
    converged solves made before are taken from it (:mod:`.study_cache`)."""
    seqs = variant.sequences or sequences_for(params.model)
    ref = load_reference(params.model, 'passive') or load_reference(params.model)
    results: dict[str, dict[str, StepSolution]] = {c: {} for c in conditions}
    first_result: StepSolution | None = None
    for seq in seqs:
        t0 = time.perf_counter()
        run = _Sequence(params, variant, seq, options, log, mesh=mesh, cache=cache)
        log(f'  {variant.name} {seq}: solvers ready in '
            f'{run.spring.prepare(False) + run.locked.prepare(False):.1f} s')
        done: dict[str, StepSolution] = {}
        seeded: dict[str, str | None] = {}          # condition -> the condition it started from
        for cond, parent in ORDER:
            if cond not in conditions:
                continue
            seed = done.get(parent) if parent else None
            other = (seeds or {}).get(cond, {}).get(seq)
            if seed is None and other is not None:
                seeded[cond] = f'variant seed {cond}'
                log(f'  {variant.name} {seq} {cond}: from the other variant\'s solution')
                sol = run.solve(cond, speeds.get(cond), other, False)
            elif seed is None and not done:
                seeded[cond] = None
                own = load_reference(params.model, 'passive', seq) if seq != 'paper' else None
                # borrowed starts (one rule, here and for a failed own start): the cheapest
                # verified optimum another sequence found at this condition, then the first
                # one; neither is better everywhere (from the cheapest, ts-after-to at 1.4
                # converged unverified where the first had verified it)
                cheapest = _cheapest_other(results[cond], seq)
                borrowed = [x for x in (cheapest, first_result) if _ok(x)]
                if len(borrowed) == 2 and borrowed[0] is borrowed[1]:
                    borrowed.pop()
                start = own or (borrowed.pop(0) if borrowed else ref)
                sol = _first(run, cond, speeds.get(cond), start, log)
                for other in borrowed:
                    if _ok(sol):
                        break
                    # the seed did not reach the speed: start again from the optimum an
                    # earlier sequence found (its gait at this speed, resequenced)
                    seeded[cond] = f'{other.sequence} optimum'
                    which = 'cheapest' if other is cheapest else 'first'
                    log(f'  {variant.name} {seq} {cond}: again, from the {other.sequence} '
                        f'sequence\'s optimum (the {which} borrowed start)')
                    again = _first(run, cond, speeds.get(cond), other, log)
                    sol = again if _ok(again) else sol
            else:
                seed = seed or next(iter(done.values()))
                seeded[cond] = next((c for c, x in done.items() if x is seed), None)
                same = same_toe(cond, seed)
                sol = run.solve(cond, speeds.get(cond), seed, same)
            results[cond][seq] = sol
            if _ok(sol):
                done[cond] = sol
                if first_result is None:
                    first_result = sol
                if solved is not None:
                    solved.setdefault(cond, {})[seq] = sol
        # a condition that failed gets more starts: from its nearest solved neighbour, then
        # from the cheapest optimum another sequence found there (resequenced); none for a
        # sequence that solved no condition at all
        for cond in [c for c, _ in ORDER if c in conditions and c not in done]:
            near = _nearest(cond, done)
            if near is None:
                break
            starts = [] if near == seeded.get(cond) else [(f'{near} Nm/deg', done[near])]
            other = _cheapest_other(results[cond], seq)
            if _ok(other) and seeded.get(cond) != f'{other.sequence} optimum':
                starts.append((f"the {other.sequence} sequence's optimum", other))
            for label, seed in starts:
                log(f'  {variant.name} {seq} {cond}: again, from {label}')
                if seed.sequence == seq:
                    same = same_toe(cond, seed)
                    sol = run.solve(cond, speeds.get(cond), seed, same)
                else:
                    sol = _first(run, cond, speeds.get(cond), seed, log)
                if _ok(sol) or not _ok(results[cond][seq]):
                    results[cond][seq] = sol
                if _ok(sol):
                    done[cond] = sol
                    if solved is not None:
                        solved.setdefault(cond, {})[seq] = sol
                    break
        log(f'  {variant.name} {seq}: {time.perf_counter() - t0:.0f} s')
    points = []
    for cond in conditions:
        tried = {s: {'cost': float(x.stats['cost']), 'verified': bool(x.verified),
                     'converged': bool(x.stats['success']), 'status': x.stats['status'],
                     'nodes_per_domain': (x.options or {}).get('nodes_per_domain'),
                     'domain_points': list((x.options or {}).get('domain_points') or []),
                     'verification': verification_note(x.verification)[1]}
                 for s, x in results[cond].items()}
        ok = [x for x in results[cond].values() if _ok(x)]
        points.append(point_dict(cond, min(ok, key=lambda x: x.stats['cost']) if ok else None,
                                 tried))
    return points
