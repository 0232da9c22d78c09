"""Causal contact detector of one force plate for live streams, one sample at a time.
ROS-free. Forces [N], stamps [s] in the stream's clock."""
from __future__ import annotations

import math


class PlateStream:
    """Causal contact detector of one plate: hysteresis thresholds, and unloaded dips
    shorter than ``min_flight_s`` kept inside one contact (as offline). A heel strike is
    decided at the sample that crosses the threshold; a toe-off once the plate has stayed
    unloaded for ``min_flight_s`` (its time is still the interpolated crossing)."""

    def __init__(self, name: str, on_n: float, off_n: float, min_flight_s: float):
        self.name, self.on_n, self.off_n, self.min_flight = name, on_n, off_n, min_flight_s
        self.loaded = None
        self.last = None                   # (t, fz)
        self.pending_off = None            # crossing time of a fall not yet decided
        self.cop = (math.nan, math.nan)
        self.period = None                 # smallest sample interval seen [s]

    def push(self, t: float, fz: float, cop_xy) -> list[tuple[str, float]]:
        out = []
        if not math.isfinite(fz):
            return out
        if self.last is not None and t <= self.last[0]:
            raise ValueError(f'{self.name}: stamp {t:.6f} s not after {self.last[0]:.6f} s')
        if self.last is not None:
            dt = t - self.last[0]
            self.period = dt if self.period is None else min(self.period, dt)
        if fz > self.on_n and all(math.isfinite(c) for c in cop_xy):
            self.cop = cop_xy
        if self.loaded is None:
            self.loaded = fz > self.on_n
        elif not self.loaded and fz > self.on_n:
            self.loaded = True
            if self.pending_off is not None:          # a dip, not a flight
                self.pending_off = None
            else:
                out.append(('heel_strike', self._cross(t, fz, self.on_n)))
        elif self.loaded and fz < self.off_n:
            self.loaded = False
            self.pending_off = self._cross(t, fz, self.off_n)
        if self.pending_off is not None and not self.loaded and \
                t - self.pending_off >= self.min_flight:
            out.append(('toe_off', self.pending_off))
            self.pending_off = None
        self.last = (t, fz)
        return out

    def _cross(self, t, fz, level) -> float:
        t0, f0 = self.last
        return t0 + (level - f0) / (fz - f0) * (t - t0) if fz != f0 else t
