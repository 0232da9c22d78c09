"""What a toe-joint impedance controller should command now. ROS-free.

A reference for device teams: it holds the current gait domain's stiffness [N*m/rad],
damping [N*m*s/rad] and equilibrium angle [rad] (toe_opt convention: positive =
dorsiflexion), the three numbers an impedance API such as the Open-Source Leg's
``opensourceleg`` (``set_impedance_gains(K, B)`` and an output-position equilibrium) takes.

- The domain follows the gait events: the event that opens a domain of the schedule (its
  name's first code, e.g. ``RHO`` for ``RHO_LHS``) switches to it, for either foot (the
  schedule's step is mirrored for the other leg, as the optimizer does).
- A value that is missing, not finite or negative is never commanded: that domain gets the
  safe passive setting instead, and the reason says so.
- No schedule, or no gait event for ``event_timeout_s``: the safe passive setting.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..event_codes import EVENT_WORDS, SIDE_LETTER, EventClock, opening_codes



class ControlError(ValueError):
    """A setting that cannot be used (the message says which and why)."""


@dataclass(frozen=True)
class Impedance:
    stiffness_nm_per_rad: float
    damping_nm_s_per_rad: float
    equilibrium_angle_rad: float

    def problem(self) -> str | None:
        """Why these values must not be commanded, or None."""
        for name, v in (('stiffness', self.stiffness_nm_per_rad),
                        ('damping', self.damping_nm_s_per_rad),
                        ('equilibrium angle', self.equilibrium_angle_rad)):
            if v is None or not isinstance(v, (int, float)) or not math.isfinite(v):
                return f'{name} {v!r} is not a finite number'
        if self.stiffness_nm_per_rad < 0 or self.damping_nm_s_per_rad < 0:
            return 'negative stiffness or damping'
        if abs(self.equilibrium_angle_rad) > math.pi / 2:
            return f'equilibrium angle {self.equilibrium_angle_rad:.3f} rad beyond 90 deg'
        return None


@dataclass(frozen=True)
class Command:
    impedance: Impedance
    domain: str                  # the schedule's domain name, or 'safe_passive'
    reason: str                  # why this command ('event LHO', 'no schedule', ...)


class ImpedanceHold:
    """Feed it the schedule, the events and the clock; read :attr:`command`."""

    def __init__(self, safe: Impedance, event_timeout_s: float = 1.5):
        if safe.problem():
            raise ControlError(f'safe passive setting: {safe.problem()}')
        if not (math.isfinite(event_timeout_s) and event_timeout_s > 0):
            raise ControlError(f'event_timeout_s must be > 0, got {event_timeout_s!r}')
        self.safe, self.timeout = safe, event_timeout_s
        self._domains: dict[str, tuple[str, Impedance | None, str | None]] = {}
        self._schedule_id = ''
        self._last_event: float | None = None
        self._clock = EventClock()
        self.command = Command(safe, 'safe_passive', 'no schedule yet')

    def set_schedule(self, solution_id: str,
                     domains: list[tuple[str, Impedance]]) -> list[str]:
        """A new schedule: (domain name, impedance) in time order. Returns the problems met
        (each domain with unusable values is held at the safe setting)."""
        usable, problems = [], []
        for name, imp in domains:
            try:
                opening_codes([name])
            except ValueError as exc:
                problems.append(str(exc))
                continue
            bad = imp.problem()
            if bad:
                problems.append(f'domain {name}: {bad}; held at the safe setting')
            usable.append((name, None if bad else imp, bad))
        table = {code: usable[k] for code, k in opening_codes(d[0] for d in usable).items()}
        self._domains, self._schedule_id = table, solution_id
        # the domain held now takes the new schedule's values (the safe setting when the new
        # schedule lacks it or its values are unusable)
        now = next((v for v in table.values() if v[0] == self.command.domain), None)
        if now is not None and now[1] is not None:
            self._set(Command(now[1], now[0], f'schedule {solution_id}'))
        else:
            self._set(Command(self.safe, 'safe_passive',
                              f'schedule {solution_id}: waiting for a domain-opening event'))
        return problems

    def on_event(self, side: str, kind: str, now: float,
                 stamp: float | None = None) -> Command | None:
        """A gait event at wall time ``now`` [s], stamped ``stamp`` [s] (its own time, if
        known); the new command if it changes. An event stamped before the one that opened
        the current domain arrived late and changes nothing (:class:`EventClock`)."""
        code = SIDE_LETTER.get(side, '?') + EVENT_WORDS.get(kind, '?')
        self._last_event = now
        if not self._domains:
            return self._set(Command(self.safe, 'safe_passive', 'no schedule yet'))
        hit = self._domains.get(code)
        if hit is None:
            return None                         # not a domain boundary: keep the command
        if stamp is not None and not self._clock.fresh(stamp):
            return None                         # late: the walker is past it
        name, imp, bad = hit
        if imp is None:
            return self._set(Command(self.safe, 'safe_passive', f'event {code}: {name} {bad}'))
        return self._set(Command(imp, name, f'event {code}'))

    def tick(self, now: float) -> Command | None:
        """Called periodically: the safe setting once the events have stopped."""
        if self._last_event is not None and now - self._last_event > self.timeout and \
                self.command.domain != 'safe_passive':
            return self._set(Command(self.safe, 'safe_passive',
                                     f'no gait event for {self.timeout:g} s'))
        return None

    def clear_schedule(self, reason: str) -> Command | None:
        self._domains, self._schedule_id = {}, ''
        return self._set(Command(self.safe, 'safe_passive', reason))

    def _set(self, cmd: Command) -> Command | None:
        if cmd == self.command:
            return None
        self.command = cmd
        return cmd
