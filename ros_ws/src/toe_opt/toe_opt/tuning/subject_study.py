"""The model study per subject: each body at its own height, mass and measured speed.

For one variant and one contact sequence, every subject is solved at the tested conditions
(the spring chain of :data:`model_study.ORDER`), then the free-k passive spring (k*). The
subjects are solved tallest first (the shipped passive reference is a 1.83 m body), each from
the one before it, the next shorter body: its solution of the same condition, scaled to the
new body, then a speed ramp to the new speed. The tallest starts from the sequence's own
shipped passive reference where there is one. The recommendation is the tested condition
with the lowest *converged and verified* cost. Units: m, kg, m/s; k* in N m/rad and Nm/deg.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

from ..collocation.transcription import SolveOptions
from ..model.anthropometry import Anthropometry
from ..model.stiffness import DEG
from ..solutions.reference import load_reference, sequence_reference
from ..solutions.solution import StepSolution
from .model_study import ORDER, Log, _first, _nearest, _ok, _Sequence, same_toe
from .variants import Variant


@dataclass(frozen=True)
class Subject:
    subject: int
    height_m: float
    mass_kg: float
    speeds_m_s: dict          # condition -> measured speed [m/s]


def _k_star(run: _Sequence, speed: float | None, seed: StepSolution) -> StepSolution:
    pb = run.spring
    pb.fix_stiffness(None)
    if run.variant.speed_matched:
        pb.match_speed(speed)
    pb.warm_start(seed.traj, seed.params, dual=False)
    traj, stats = pb.solve(None)
    return StepSolution.from_problem(pb, traj, stats)


def run_subjects(subjects: list[Subject], variant: Variant, options: SolveOptions, log: Log,
                 conditions=('0.56', '0.98', '1.4'), sequence: str = 'paper',
                 on_subject=None, mesh: str = 'equal-step') -> list[dict]:
    """Per subject: cost and verdict per condition, the recommended condition (lowest
    verified cost; None if no condition verified) and k* (None unless verified).
    ``on_subject(rows)`` is called with the rows so far after every subject (to save a
    long run as it goes)."""
    order = sorted(subjects, key=lambda s: -s.height_m)
    first = order[0]
    p0 = Anthropometry.from_subject(first.height_m, first.mass_kg, '9link')
    run = _Sequence(p0, variant, sequence, options, log, mesh=mesh)
    # the sequence's own shipped passive reference (as the model study starts a sequence),
    # else the paper sequence's, resequenced
    ref = sequence_reference('9link', 'passive', sequence) or load_reference('9link')
    previous: dict[str, StepSolution] = {}
    paper: list[_Sequence] = []             # the paper sequence's NLPs, built when needed
    out = []
    for subj in order:
        t0 = time.perf_counter()
        params = Anthropometry.from_subject(subj.height_m, subj.mass_kg, '9link')
        for r in [run] + paper:
            r.params = params               # every NLP of the run takes it when next used
            r.spring.set_subject(params)
            r.locked.set_subject(params)
        log(f' subject {subj.subject}: {subj.height_m:.2f} m / {subj.mass_kg:.1f} kg')
        done: dict[str, StepSolution] = {}
        points = {}
        seeded: dict[str, str] = {}         # condition -> this body's condition it started from
        for cond, parent in ORDER:
            if cond not in conditions:
                continue
            speed = subj.speeds_m_s.get(cond)
            if parent in done:                           # this subject's neighbour
                seeded[cond] = parent
                sol = _first(run, cond, speed, done[parent], log, same=True)
            else:           # another body (this condition, else any), else the reference
                seed = (previous.get(cond) or next(iter(done.values()), None)
                        or next(iter(previous.values()), None) or ref)
                sol = _first(run, cond, speed, seed, log)
                if seed is ref and sequence != 'paper' and not _ok(sol):
                    sol = _from_paper_optimum(run, paper, cond, speed, sol, variant,
                                              options, log, mesh)
            points[cond] = _point(sol)
            if _ok(sol):
                done[cond] = previous[cond] = sol
        # a condition that failed: once more, from this body's nearest solved condition
        for cond in [c for c, _ in ORDER if c in conditions and c not in done]:
            near = _nearest(cond, done)
            if near is None:
                break
            if near == seeded.get(cond):
                continue                    # the same start again would fail the same way
            log(f'  {variant.name} {sequence} {cond}: again, from {near} Nm/deg')
            sol = _first(run, cond, subj.speeds_m_s.get(cond), done[near], log,
                         same=same_toe(cond, done[near]))
            if _ok(sol):
                points[cond] = _point(sol)
                done[cond] = previous[cond] = sol
        k_star = None
        if done:
            ks = _k_star(run, subj.speeds_m_s.get('0.98'), done.get('0.98')
                         or next(iter(done.values())))
            if _ok(ks) and ks.traj.stiffness is not None:
                k_star = float(ks.traj.stiffness[0])
        out.append({'subject': subj.subject, 'height_m': subj.height_m,
                    'mass_kg': subj.mass_kg, 'speeds_m_s': dict(subj.speeds_m_s),
                    'points': points, **recommendation(points),
                    'k_star_nm_per_rad': k_star,
                    'k_star_nm_per_deg': None if k_star is None else k_star * DEG,
                    'wall_time_s': time.perf_counter() - t0})
        log(f' subject {subj.subject}: recommended {out[-1]["recommended"]}, k* '
            + ('none' if k_star is None else f'{k_star * DEG:.3f} Nm/deg')
            + f' ({out[-1]["wall_time_s"]:.0f} s)')
        if on_subject is not None:
            on_subject(sorted(out, key=lambda r: r['subject']))
    return sorted(out, key=lambda r: r['subject'])


def _point(sol: StepSolution) -> dict:
    return {'cost': float(sol.stats['cost']), 'converged': bool(sol.stats['success']),
            'verified': bool(sol.verified)}


def _from_paper_optimum(run: _Sequence, paper: list, cond: str, speed, sol: StepSolution,
                        variant: Variant, options: SolveOptions, log: Log,
                        mesh: str) -> StepSolution:
    """A start from the reference that failed in another sequence, again from the paper
    sequence's optimum at the same condition, body and speed (the model study's borrowed
    start: from a paper-formulation reference the speed-matched coincident solve crept for
    1000 iterations per ramp step). ``sol`` stands when that does not converge and verify."""
    if not paper:
        paper.append(_Sequence(run.params, variant, 'paper', options, log, mesh=mesh))
    pap = paper[0]
    ref = load_reference('9link', 'passive') or load_reference('9link')
    base = _first(pap, cond, speed, ref, log)
    if not _ok(base):
        return sol
    log(f'  {variant.name} {run.sequence} {cond}: again, from the paper sequence\'s optimum')
    again = _first(run, cond, speed, base, log)
    return again if _ok(again) else sol


def recommendation(points: dict) -> dict:
    """``recommended``: the tested condition with the lowest cost, only when *every* tested
    condition converged and verified (a comparison needs all of them), else None;
    ``cheapest_verified``: the lowest-cost condition among those that did."""
    ok = {c: p['cost'] for c, p in points.items() if p['converged'] and p['verified']}
    return {'recommended': min(ok, key=ok.get) if ok and len(ok) == len(points) else None,
            'cheapest_verified': min(ok, key=ok.get) if ok else None}


def recommendation_spread(rows: list[dict]) -> dict:
    """Why the recommendations are (or are not) the same: per condition pair, the range over
    subjects of the relative cost difference; and the range of k*."""
    conds = sorted({c for r in rows for c in r['points']}, key=float)
    pairs = {}
    for i, a in enumerate(conds):
        for b in conds[i + 1:]:
            d = [(r['points'][b]['cost'] - r['points'][a]['cost']) / r['points'][a]['cost']
                 for r in rows if all(r['points'].get(c, {}).get('verified') and
                                      r['points'][c]['converged'] for c in (a, b))]
            if d:
                pairs[f'{b} vs {a}'] = {'min': min(d), 'max': max(d), 'n': len(d)}
    ks = [r['k_star_nm_per_deg'] for r in rows if r['k_star_nm_per_deg'] is not None]
    return {'relative_cost_difference': pairs,
            'k_star_nm_per_deg': {'min': min(ks), 'max': max(ks), 'n': len(ks)} if ks
            else None,
            'recommendations': sorted({r['recommended'] for r in rows
                                       if r['recommended'] is not None}, key=float)}


def subjects_from_study(study, conditions) -> list[Subject]:
    """The study's subjects with their measured speed per condition."""
    st = study.spatiotemporal
    out = []
    for _, s in study.subjects.sort_values('subject').iterrows():
        rows = st[st.subject == s.subject]
        speeds = {c: float(rows[rows.condition == c].speed_m_s.iloc[0])
                  for c in conditions if (rows.condition == c).any()}
        out.append(Subject(int(s.subject), float(s.height_m), float(s.mass_kg), speeds))
    return out
