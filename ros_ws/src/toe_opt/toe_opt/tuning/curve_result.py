"""The spring curve's results: its points (the starts of each stiffness and the best
verified solution), the free-k optimum, and their JSON (k in N m/rad; Nm/deg for display).
Computed by :mod:`toe_opt.tuning.spring_curve`."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..model.anthropometry import Anthropometry
from ..model.stiffness import DEG
from ..model.walker import Walker
from ..solutions.gait_metrics import finite_or_none, gait_metrics
from ..solutions.solution import StepSolution

TESTED_NM_PER_DEG = (0.0, 0.56, 0.98, 1.4, math.inf)     # the study's five conditions
AGREE_TOL = 1e-3                # starts within this cost of the best agree with it


def nm_per_deg_label(k: float):
    """A stiffness in Nm/deg for JSON: a number, or the string 'inf'."""
    return 'inf' if math.isinf(k) else round(float(k), 6)


@dataclass
class Start:
    kind: str
    cost: float
    converged: bool
    verified: bool
    iterations: int
    solve_time_s: float


@dataclass
class CurvePoint:
    """One stiffness of the curve: its starts and the best verified solution (``best``, the
    result) and the best converged one, verified or not (``best_converged``: only ever a
    start for another solve, never a result)."""

    k_nm_per_rad: float                      # inf: locked toe
    starts: list[Start] = field(default_factory=list)
    best: StepSolution | None = None
    best_converged: StepSolution | None = None

    @property
    def k_nm_per_deg(self) -> float:
        return self.k_nm_per_rad * DEG

    @property
    def cost(self) -> float:
        return self.best.stats['cost'] if self.best is not None else math.nan

    @property
    def agreeing_starts(self) -> int:
        if self.best is None:
            return 0
        return sum(1 for s in self.starts if s.converged and s.verified
                   and s.cost <= self.cost + AGREE_TOL)

    def consider(self, start: Start, sol: StepSolution) -> None:
        self.starts.append(start)
        if start.converged and start.verified and (self.best is None or start.cost < self.cost):
            self.best = sol
        if start.converged and (self.best_converged is None
                                or start.cost < self.best_converged.stats['cost']):
            self.best_converged = sol

    def to_dict(self) -> dict:
        walker = Walker(self.best.params) if self.best is not None else None
        m = gait_metrics(self.best, walker) if walker is not None else {}
        d = {'k_nm_per_deg': nm_per_deg_label(self.k_nm_per_deg),
             'k_nm_per_rad': nm_per_deg_label(self.k_nm_per_rad),
             'cost': finite_or_none(self.cost),
             'converged': self.best is not None or any(s.converged for s in self.starts),
             'verified': self.best is not None,
             'starts': len(self.starts), 'agreeing_starts': self.agreeing_starts,
             'active_bounds': [] if self.best is None
             else self.best.active_bounds(walker),
             'start_costs': {s.kind: {'cost': finite_or_none(s.cost), 'converged': s.converged,
                                      'verified': s.verified} for s in self.starts}}
        for key in ('heel_off_pct_gait_cycle', 'stance_pct_gait_cycle', 'stance_time_s',
                    'step_length_m', 'speed_m_s', 'peak_toe_angle_deg', 'peak_toe_torque_nm',
                    'toe_work_j'):
            d[key] = finite_or_none(m.get(key))
        return d


@dataclass
class Optimum:
    """The free-k optimum and how it compares with the curve."""

    k_nm_per_rad: float
    cost: float
    verified: bool
    agrees: bool
    note: str
    solution: StepSolution | None = None

    def to_dict(self) -> dict:
        return {'k_nm_per_deg': finite_or_none(self.k_nm_per_rad * DEG),
                'k_nm_per_rad': finite_or_none(self.k_nm_per_rad),
                'cost': finite_or_none(self.cost), 'verified': self.verified,
                'agrees_with_curve': self.agrees, 'note': self.note}


@dataclass
class SpringCurve:
    params: Anthropometry
    points: list[CurvePoint]
    optimum: Optimum
    wall_time_s: float = 0.0

    def point(self, k_nm_per_deg: float) -> CurvePoint:
        for p in self.points:
            if math.isclose(p.k_nm_per_deg, k_nm_per_deg, abs_tol=1e-9) or \
                    (math.isinf(p.k_nm_per_deg) and math.isinf(k_nm_per_deg)):
                return p
        raise KeyError(k_nm_per_deg)

    def argmin(self, springs_only: bool = False) -> CurvePoint | None:
        """The verified point of lowest cost (``springs_only``: finite k only)."""
        ok = [p for p in self.points if p.best is not None
              and (not springs_only or math.isfinite(p.k_nm_per_rad))]
        return min(ok, key=lambda p: p.cost) if ok else None

    def best_tested(self) -> CurvePoint | None:
        """Of the study's five springs, the verified one of lowest cost."""
        ok = [p for p in self.points if p.best is not None and any(
            p.k_nm_per_deg == k or (math.isinf(k) and math.isinf(p.k_nm_per_deg))
            for k in TESTED_NM_PER_DEG)]
        return min(ok, key=lambda p: p.cost) if ok else None



def nearest_tested(k_nm_per_rad: float) -> float:
    """The tested condition (Nm/deg; inf) nearest to k, compared in Nm/deg; the locked toe is
    only nearest to an infinite k."""
    if math.isinf(k_nm_per_rad):
        return math.inf
    k = k_nm_per_rad * DEG
    return min((c for c in TESTED_NM_PER_DEG if math.isfinite(c)), key=lambda c: abs(c - k))


def _summary_point(p: CurvePoint | None) -> dict | None:
    return None if p is None else {'k_nm_per_deg': nm_per_deg_label(p.k_nm_per_deg),
                                   'cost': finite_or_none(p.cost)}


def curve_json(curve: SpringCurve) -> dict:
    arg, spring_arg = curve.argmin(), curve.argmin(springs_only=True)
    locked = [p for p in curve.points if math.isinf(p.k_nm_per_rad) and p.best is not None]
    note = ''
    if locked and curve.optimum.verified and locked[0].cost < curve.optimum.cost - AGREE_TOL:
        note = (f'the locked toe (rigid foot, 7-link sequence) costs {locked[0].cost:.4f}, '
                f'less than the best spring ({curve.optimum.cost:.4f} at '
                f'{curve.optimum.k_nm_per_rad * DEG:.3f} Nm/deg)')
    return {'model': curve.params.model, 'height_m': curve.params.height_m,
            'mass_kg': curve.params.mass_kg, 'toe_model': 'passive',
            'points': [p.to_dict() for p in curve.points],
            'optimum': curve.optimum.to_dict(),
            'curve_argmin': _summary_point(arg),
            'spring_argmin': _summary_point(spring_arg),
            'best_tested_spring': _summary_point(curve.best_tested()),
            'locked_vs_spring': note,
            'nearest_tested_spring_nm_per_deg': nm_per_deg_label(
                nearest_tested(curve.optimum.k_nm_per_rad))
            if math.isfinite(curve.optimum.k_nm_per_rad) else None,
            'wall_time_s': curve.wall_time_s,
            'units': {'k': 'N m/rad (k_nm_per_deg for display)', 'cost': 'N m^2 s / N',
                      'toe_work_j': 'J per gait cycle, both toes over one step'}}


def predictions(doc: dict) -> list[dict]:
    """The curve's points at the five tested springs (from a curve_json document)."""
    want = [nm_per_deg_label(k) for k in TESTED_NM_PER_DEG]
    by_k = {p['k_nm_per_deg']: p for p in doc['points']}
    return [by_k[k] for k in want if k in by_k]
