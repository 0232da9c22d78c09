"""One contact sequence of the model study: its NLPs (spring, locked toe) and their meshes.

Sequences are compared at one time resolution, the paper sequence's points per step at
``nodes_per_domain`` (5 domains x 11 points: 25 Hermite-Simpson intervals). Two meshes
(``SolveOptions`` via :data:`MESHES`):

- ``'per-domain'``: every domain gets the same count (:func:`nodes_for`), as the paper's
  transcription does. A 0.62 s swing domain then has the intervals of a 0.10 s push-off
  domain: at 0 Nm/deg the free swing toe was under-resolved there (coincident, 19 points:
  energy residual 3.3 %, unverified).
- ``'equal-step'``: the step's intervals shared in proportion to the domain durations
  (:func:`~toe_opt.collocation.options.allocate_points`) of the optimum: a solve on the
  current mesh (first: per-domain) whose durations would give a domain more than one
  interval more or less is solved again on the re-allocated mesh, warm from itself, and
  later solves of the sequence stay on it; the first result and mesh stand if that solve
  does not converge or lands in another basin (:func:`kept_after_remesh`). Same case: (41, 9, 7) points, energy residual
  0.4 %, verified. (Allocating from the seed before the first solve instead: the paper
  sequence's first speed-ramp step crept to 1000 iterations.)
"""
from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import Callable

import numpy as np

from ..collocation.guesses import domain_ends_from
from ..collocation.options import allocate_points
from ..collocation.transcription import SolveOptions, StepProblem
from ..model.anthropometry import Anthropometry
from ..model.gait_domains import domains_for, sequence_named
from ..model.stiffness import DEG
from ..model.toe_models import toe_locked
from ..solutions.reference import toes_flat
from ..solutions.solution import StepSolution
from ..verification.checks import verification_note
from .study_cache import StudyCache

Log = Callable[[str], None]
MESHES = ('equal-step', 'per-domain')
REALLOCATE_INTERVALS = 1     # re-solve when a domain's share moves by more than this
REMESH_COST_TOL = 0.05       # the same optimum on another mesh: cost within 5 %


def k_nm_per_rad(condition: str) -> float:
    return math.inf if condition == 'inf' else float(condition) / DEG


def nodes_for(model: str, sequence: str, nodes_per_domain: int) -> int:
    """Collocation points per domain that give ``sequence`` the points per step of the
    paper's sequence at ``nodes_per_domain`` (odd, at least that many): sequences are
    compared at one time resolution. The coincident sequence's 3 domains on 11 points each
    had 16 intervals per step against 25, and its solves failed the energy check where the
    same gait on 19 points passed it (0.023 against 0.004)."""
    n = len(domains_for(model, sequence))
    m = nodes_per_domain * len(domains_for(model, 'paper')) / n
    return max(nodes_per_domain, 2 * int(round((m - 1) / 2)) + 1)


def step_intervals(model: str, nodes_per_domain: int) -> int:
    """Hermite-Simpson intervals per step of the paper's sequence at ``nodes_per_domain``."""
    return len(domains_for(model, 'paper')) * ((nodes_per_domain - 1) // 2)


def durations_in(sol: StepSolution, domains) -> np.ndarray:
    """``sol``'s domain durations [s] mapped onto ``domains`` (another sequence: its events
    at the source's event times, as :meth:`resequenced_guess` places them)."""
    if list(sol.domain_names) == [d.name for d in domains]:
        return np.asarray(sol.traj.durations, float)
    src = domains_for(sol.params.model, sequence_named(sol.params.model, sol.domain_names))
    ends = domain_ends_from(np.cumsum(sol.traj.durations), [len(d.events) for d in src],
                            [len(d.events) for d in domains])
    return np.diff(np.r_[0.0, np.maximum.accumulate(ends)])


def kept_after_remesh(first: StepSolution, again: StepSolution) -> bool:
    """Whether the re-meshed solve replaces the first: it converged, and it is verified where
    the first was not, or it is the same optimum on the new mesh (cost within
    REMESH_COST_TOL; a larger change is another basin: ho-after-lhs at 0.98 went from a
    verified 4.41 to 6.28, warm from itself)."""
    if not again.stats['success']:
        return False
    if again.verified and not first.verified:
        return True
    a, b = float(again.stats['cost']), float(first.stats['cost'])
    return bool(again.verified) >= bool(first.verified) and abs(a - b) <= REMESH_COST_TOL * abs(b)


class StudySequence:
    """The NLPs of one variant and one contact sequence (spring and locked toe), one per
    mesh it has used; ``spring`` / ``locked``: those of the current mesh. ``cache``: converged
    solves are taken from it and kept in it (:mod:`.study_cache`)."""

    def __init__(self, params: Anthropometry, variant, sequence: str, options: SolveOptions,
                 log: Log, mesh: str = 'equal-step', cache: StudyCache | None = None):
        if mesh not in MESHES:
            raise ValueError(f'mesh {mesh!r}: one of {", ".join(MESHES)}')
        nodes = nodes_for(params.model, sequence, options.nodes_per_domain)
        self.base = replace(options, toe='passive', sequence=sequence,
                            objective=variant.objective, speed_matched=variant.speed_matched,
                            work_weight=variant.work_weight,
                            negative_work_ratio=variant.negative_work_ratio,
                            torque_rate_time_s=variant.torque_rate_time_s,
                            effort_norm=variant.effort_norm,
                            nodes_per_domain=nodes,
                            domain_points=())
        self.params, self.variant, self.sequence, self.log = params, variant, sequence, log
        self.mesh, self.cache = mesh, cache
        self.intervals = step_intervals(params.model, options.nodes_per_domain)
        self._problems: dict[tuple, StepProblem] = {}
        self._points = {False: (), True: ()}            # locked -> current domain_points
        self.spring, self.locked = self._problem(False, ()), self._problem(True, ())

    def _problem(self, locked: bool, points: tuple) -> StepProblem:
        key = (locked, tuple(points))
        pb = self._problems.get(key)
        if pb is None:
            opts = replace(self.base, domain_points=tuple(points))
            if locked:
                opts = replace(opts, toe='locked', toe_stiffness_lock=True)
            pb = self._problems[key] = StepProblem(self.params, opts)
        pb.set_subject(self.params)
        self._points[locked] = tuple(points)
        if locked:
            self.locked = pb
        else:
            self.spring = pb
        return pb

    def use_mesh(self, locked: bool, points) -> None:
        """Solve the spring (or ``locked``) toe on ``points`` per domain from now on (empty:
        the uniform mesh)."""
        self._problem(locked, tuple(int(n) for n in points))

    def _allocation(self, locked: bool, sol: StepSolution) -> tuple:
        doms = (self.locked if locked else self.spring).domains
        return allocate_points(durations_in(sol, doms), self.intervals)

    def solve(self, condition: str, speed: float | None, seed: StepSolution | None,
              same_structure: bool) -> StepSolution:
        """Solve on the current mesh; on the equal-step mesh a converged optimum whose
        durations would move a domain's share by more than REALLOCATE_INTERVALS is solved
        again on its own allocation, warm from itself, which then becomes the current mesh
        (kept only if that solve converges: else the first result and mesh stand)."""
        locked = math.isinf(k_nm_per_rad(condition))
        pts = self._points[locked]
        pb = self._problem(locked, pts)
        same = same_structure and (seed is None or seed.options.get('domain_points', ())
                                   in (tuple(pts), list(pts)))
        sol = self._solve_on(pb, condition, speed, seed, same)
        if self.mesh != 'equal-step' or not sol.stats['success']:
            return sol
        new = self._allocation(locked, sol)
        now = [int(n) for n in pb.points]
        if np.max(np.abs(np.subtract(new, now))) // 2 <= REALLOCATE_INTERVALS:
            return sol
        self.log(f'    {self.sequence} {condition}: mesh {list(now)} -> {list(new)} points '
                 f'(the optimum\'s durations), solved again from it')
        again = self._solve_on(self._problem(locked, new), condition, speed, sol, False)
        if kept_after_remesh(sol, again):
            return again
        self.log(f'    {self.sequence} {condition}: kept the {list(now)} result (the re-meshed '
                 f'solve {"did not converge" if not again.stats["success"] else "left the basin"}'
                 f': cost {again.stats["cost"]:.4f} against {sol.stats["cost"]:.4f})')
        self._problem(locked, pts)                      # back to the mesh that converged
        return sol

    def _solve_on(self, pb: StepProblem, condition: str, speed: float | None,
                  seed: StepSolution | None, same_structure: bool) -> StepSolution:
        k = k_nm_per_rad(condition)
        pb.fix_stiffness(0.0 if math.isinf(k) else k)
        if self.variant.speed_matched:
            pb.match_speed(speed)
        if seed is None:
            raise ValueError('no initial guess')
        rows = seed.domain_names == [d.name for d in pb.domains] \
            and toe_locked(seed.options or {}) == math.isinf(k)
        start = ('dual' if same_structure else 'nearby') if rows else 'resequenced'
        key = None if self.cache is None else self.cache.key(
            pb, k, speed if self.variant.speed_matched else None, seed, start)
        if key is not None:
            sol, note = self.cache.load(key)
            if note:
                self.log(f'    {note}')
            if sol is not None:
                self._report(pb, condition, sol, ' (cached)')
                return sol
        if rows:
            # the same contact rows, a nearby problem: small barrier when not a dual warm start
            pb.warm_start(seed.traj, seed.params, dual=same_structure, nearby=True)
        else:
            # another sequence, or the locked toe's contact rows against a spring's (either
            # way round): forces mapped by contact point; into the locked toe with toes flat
            pb.resequenced_guess((toes_flat(seed) if math.isinf(k) else seed).traj,
                                 seed.domain_names, seed.params)
        t0 = time.monotonic()
        last = [t0]

        def beat(it, cost, inf):
            if time.monotonic() - last[0] >= 10.0:
                last[0] = time.monotonic()
                self.log(f'    ... {self.variant.name} {self.sequence} {condition}: '
                         f'iteration {it}, cost {cost:.4f}, infeasibility {inf:.1e}')
        traj, stats = pb.solve(beat)
        sol = StepSolution.from_problem(pb, traj, stats)
        self._report(pb, condition, sol)
        if key is not None:
            self.cache.store(key, sol)
        return sol

    def _report(self, pb: StepProblem, condition: str, sol: StepSolution, note: str = ''):
        stats = sol.stats
        self.log(f'  {self.variant.name:<18} {self.sequence:<13} {condition:>5} Nm/deg  '
                 f'{stats["status"]:<26} {stats["iterations"]:4d} it '
                 f'{stats["solve_time_s"]:6.1f} s  cost {stats["cost"]:.4f}  '
                 f'{verification_note(sol.verification)[1]}'
                 + (f'  points {list(pb.points)}' if self.mesh == 'equal-step' else '') + note)
