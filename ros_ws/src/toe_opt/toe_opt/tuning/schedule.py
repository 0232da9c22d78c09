"""Stiffness schedule of one step: per-domain setpoints, lookups by domain / phase / gait event,
the four-state impedance mapping, and the device-spring recommendation (the catalogue:
:mod:`.spring_catalogue`). ROS-free.

The step runs from left toe-off (LTO) to right toe-off (RTO), phase in [0, 1). The walk is
periodic under the leg swap, so the next step is the mirror image: an event of either side
opens the same domain (LTO and RTO open domain 0, RHO and LHO domain 1, ...). Stiffness is in
N m/rad; the equilibrium angle is 0 rad (torque = -k (angle - 0)).

Setpoints come from the solution's toe model: the optimised k_n (``per-domain``), the one
spring (``passive``), or for the ``actuated`` toe the least-squares slope of -tau on theta per
domain. A controller is never sent a negative or NaN stiffness: an actuated domain whose slope
is undefined (toe angle ~ 0) or negative (the optimal torque pushes *with* the deflection,
which no spring can) is marked ``defined = False`` and sent the nearest defined domain's value
(0 if there is none). ``held_flat`` marks domains where the stance toe is held flat on the
ground (heel, toe joint and tip in contact), so only the swinging toe feels the setpoint.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from ..event_codes import EVENT_TYPE_CODES, EVENT_WORDS, opening_codes
from ..verification.checks import verification_note
from ..solutions.solution import StepSolution, is_push_off
from ..model.gait_domains import closing_index
from ..model.stiffness import domain_stiffness, profile
from .spring_catalogue import Spring, recommend_spring



@dataclass(frozen=True)
class Setpoint:
    index: int
    name: str
    phase_start: float
    phase_end: float
    stiffness_nm_per_rad: float        # NaN when undefined
    defined: bool
    equilibrium_angle_rad: float = 0.0
    damping_nm_s_per_rad: float = 0.0
    held_flat: bool = False


@dataclass(frozen=True)
class ImpedanceState:
    name: str
    stiffness_nm_per_rad: float
    equilibrium_angle_rad: float
    damping_nm_s_per_rad: float
    phase_start: float
    phase_end: float


@dataclass
class Schedule:
    """Everything a controller needs from one solution."""

    solution_id: str
    model: str
    height_m: float
    mass_kg: float
    setpoints: list[Setpoint]
    push_off_nm_per_rad: float
    profile_phase: np.ndarray
    profile_stiffness: np.ndarray
    cost: float
    status: str
    converged: bool
    impedance: list[ImpedanceState] = field(default_factory=list)
    spring: Spring | None = None
    verified: bool = False
    verification: str = 'never checked'
    toe_model: str = 'actuated'
    passive_nm_per_rad: float = math.nan      # k* of the passive-spring solve (NaN: none)
    passive_verified: bool = False
    sequence: str = 'paper'                   # contact sequence of the solution
    speed_m_s: float = math.nan               # the speed a speed-matched solve held [m/s]

    # ------------------------------------------------------------------ lookups
    def by_domain(self, index: int) -> Setpoint:
        if not 0 <= index < len(self.setpoints):
            raise LookupError(f'domain index {index} out of range 0..{len(self.setpoints) - 1}')
        return self.setpoints[index]

    def by_phase(self, phase: float) -> Setpoint:
        if not (math.isfinite(phase) and 0.0 <= phase < 1.0):
            raise LookupError(f'phase {phase} outside [0, 1)')
        for sp in self.setpoints:
            if sp.phase_start <= phase < sp.phase_end:
                return sp
        return self.setpoints[-1]

    def event_code(self, event: str) -> str:
        """Normalise 'LTO', 'left_toe_off', 'toe_off', ... to a code such as 'LTO' or 'TO'."""
        e = event.strip()
        if e.upper() in self._codes:
            return e.upper()
        low = e.lower()
        for prefix, side in (('left_', 'L'), ('right_', 'R'), ('l_', 'L'), ('r_', 'R')):
            if low.startswith(prefix) and low[len(prefix):] in EVENT_WORDS:
                return side + EVENT_WORDS[low[len(prefix):]]
        if low in EVENT_WORDS:
            return EVENT_WORDS[low]
        raise LookupError(f'unknown event {event!r}; expected one of '
                          f'{sorted(self._codes)} or a name like heel_off, left_toe_off')

    @cached_property
    def _codes(self) -> dict[str, int]:
        """Event code -> index of the domain it opens (both sides, by symmetry)."""
        by_pos = opening_codes(sp.name for sp in self.setpoints)
        return {code: self.setpoints[k].index for code, k in by_pos.items()}

    def by_event(self, event: str) -> Setpoint:
        """Setpoint of the domain the walker is in after ``event`` (the last event seen)."""
        code = self.event_code(event)
        codes = self._codes
        if code in codes:
            return self.setpoints[codes[code]]
        matches = {i for c, i in codes.items() if c[1:] == code}
        if len(matches) == 1:
            return self.setpoints[matches.pop()]
        raise LookupError(f'event {event!r} does not open a domain of the {self.model} model')

    def by_gait_event(self, side: int, type_: int) -> Setpoint | None:
        """toe_msgs/GaitEvent (side 0 left / 1 right, type code) -> setpoint, or None if
        that event does not change the domain (e.g. toe-joint-off on the 7-link model)."""
        suffix = EVENT_TYPE_CODES.get(type_)
        if suffix is None or side not in (0, 1):
            raise LookupError(f'invalid gait event side={side} type={type_}')
        code = 'LR'[side] + suffix
        return self.setpoints[self._codes[code]] if code in self._codes else None


def _safe(k: float, fallback: float) -> float:
    """A stiffness a controller may receive: finite and >= 0, else the fallback."""
    return k if math.isfinite(k) and k >= 0 else fallback


def _pooled(sol: StepSolution, side: str, names: list[str], label: str) -> float:
    i = sol.coord_names.index(f'{side}_mtp')
    theta = np.concatenate([sol.traj.q[sol.domain_names.index(n)][i] for n in names])
    tau = np.concatenate([sol.traj.u[sol.domain_names.index(n)][i - 3] for n in names])
    return domain_stiffness(label, theta, tau).stiffness_nm_per_rad


def impedance_states(sol: StepSolution, setpoints: list[Setpoint],
                     damping: float = 0.0) -> list[ImpedanceState]:
    """Four-state impedance controller mapping (early/late stance, early/late swing), by the
    solution's own contact sequence.

    Stance states use the trailing (right) toe: early stance is the stance foot's flat-foot
    part (every domain up to its heel-off, RHO), late stance everything from heel-off to
    toe-off (pooled least squares). Swing states use the swinging (left) toe over the same
    step (by symmetry the right toe one step later), from LTO to its heel strike (LHS): early
    swing the first swing domain, late swing the last one; a sequence with a single swing
    domain (heel strike before heel-off) splits its phase range in two halves with the same
    value. Phases are step-phase ranges of the source domains. A pooled value that is
    undefined or negative is replaced by the first source domain's setpoint (0 for the
    7-link model).
    """
    names = sol.domain_names
    phases = [(sp.phase_start, sp.phase_end) for sp in setpoints]
    if 'r_mtp' not in sol.coord_names:
        return [ImpedanceState(n, 0.0, 0.0, damping, 0.0, 1.0)
                for n in ('early_stance', 'late_stance', 'early_swing', 'late_swing')]
    rho, lhs = closing_index(names, 'RHO'), closing_index(names, 'LHS')
    swing = (phases[0], phases[lhs])
    if lhs == 0:
        mid = 0.5 * (phases[0][0] + phases[0][1])
        swing = ((phases[0][0], mid), (mid, phases[0][1]))
    rows = [('early_stance', 'r', 0, rho + 1, (phases[0][0], phases[rho][1])),
            ('late_stance', 'r', rho + 1, len(names), (phases[rho + 1][0], phases[-1][1])),
            ('early_swing', 'l', 0, 1, swing[0]),
            ('late_swing', 'l', lhs, lhs + 1, swing[1])]
    return [ImpedanceState(label, _safe(_pooled(sol, side, names[a:b], label),
                                        setpoints[a].stiffness_nm_per_rad),
                           0.0, damping, ph[0], ph[1])
            for label, side, a, b, ph in rows]


def _held_flat(sol: StepSolution) -> list[bool]:
    return [sol.model == '9link' and 'r' in dom.flat_feet() for dom in sol.domains]


def _raw_stiffness(sol: StepSolution, summary: dict) -> list[float]:
    """Per-domain stiffness [N m/rad] as the toe model gives it (NaN where undefined)."""
    n = len(sol.domain_names)
    k = sol.traj.stiffness
    if k is not None and len(k):
        return [float(k[0 if len(k) == 1 else d]) for d in range(n)]
    return [math.nan if d['stiffness_nm_per_rad'] is None else d['stiffness_nm_per_rad']
            for d in summary['domains']]


def _fill_undefined(values: list[float]) -> tuple[list[float], list[bool]]:
    """Replace undefined / negative values by the nearest defined one (earlier wins a tie)."""
    ok = [math.isfinite(v) and v >= 0 for v in values]
    out = []
    for i, v in enumerate(values):
        if ok[i]:
            out.append(max(0.0, v))
            continue
        near = sorted((abs(j - i), j) for j in range(len(values)) if ok[j])
        out.append(values[near[0][1]] if near else 0.0)
    return out, ok


def build_schedule(sol: StepSolution, walker, solution_id: str, springs: list[Spring],
                   damping: float = 0.0, passive: StepSolution | None = None) -> Schedule:
    """Schedule of a solution (per-domain setpoints, profile, impedance, spring).

    ``passive``: the free-k passive-spring solution of the same subject, if solved; its k*
    (when verified) chooses the recommended spring, else the push-off setpoint does."""
    s = sol.summary(walker)
    values, defined = _fill_undefined(_raw_stiffness(sol, s))
    flat = _held_flat(sol)
    setpoints = [Setpoint(k, d['name'], d['phase_start'], d['phase_end'], values[k],
                          defined[k], 0.0, damping, flat[k])
                 for k, d in enumerate(s['domains'])]
    T = sol.step_time_s
    per_sample = np.concatenate([np.full(q.shape[1], sp.stiffness_nm_per_rad)
                                 for q, sp in zip(sol.traj.q, setpoints)])
    if 'r_mtp' in sol.coord_names and sol.traj.stiffness is None:
        i = sol.coord_names.index('r_mtp')
        theta = np.concatenate([q[i] for q in sol.traj.q])
        tau = np.concatenate([u[i - 3] for u in sol.traj.u])
        k_t = profile(theta, tau)
        k_t = np.where(np.isfinite(k_t) & (k_t >= 0), k_t, per_sample)
    else:
        k_t = per_sample
    phase = np.concatenate(sol.traj.t) / T
    po = [sp for sp in setpoints if is_push_off(sp.name)]
    k_po = po[0].stiffness_nm_per_rad if po else math.nan
    k_star, p_ok = math.nan, False
    if passive is not None and passive.traj.stiffness is not None and passive.verified \
            and passive.stats['success']:
        k_star, p_ok = float(passive.traj.stiffness[0]), True
    spring = recommend_spring(springs, k_star if p_ok else k_po)
    return Schedule(solution_id, sol.model, sol.params.height_m, sol.params.mass_kg, setpoints,
                    k_po, phase, k_t, s['cost'], s['ipopt_status'], bool(s['converged']),
                    impedance_states(sol, setpoints, damping), spring,
                    *verification_note(sol.verification),
                    toe_model=sol.options.get('toe', 'actuated'), passive_nm_per_rad=k_star,
                    passive_verified=p_ok, sequence=sol.sequence,
                    speed_m_s=float(sol.stats.get('speed_target_m_s') or math.nan))
