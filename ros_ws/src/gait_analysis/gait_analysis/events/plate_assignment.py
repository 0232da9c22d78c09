"""Which foot a live plate contact event belongs to, when the plate has no configured side.
ROS-free; a mixin of :class:`events.live_session.LiveSession`.

An event waits (``_pending``) until the marker frames of its own recording reach its time;
it then goes to the foot whose heel-toe midpoint lies nearest the plate's centre of pressure
(lab x, y [m]) in the frame nearest the event. An event is given up, with a warning, when the
markers restarted first, stayed silent for ``window_s`` or were evicted before it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..gait_event import GaitEvent

MAX_STREAM_LAG_S = 60.0  # marker frames kept while a plate stream lags this far behind them


@dataclass
class PendingEvent:
    """A plate contact event waiting for the marker frames that tell its foot."""
    kind: str
    t: float                      # contact time [s]
    plate: str
    cop: tuple[float, float]      # centre of pressure at the event (lab x, y) [m]
    recording: int                # the plate's recording number when it was decided


class PlateAssignment:
    """Plate events of :class:`events.live_session.LiveSession` assigned to a foot."""

    def _assign_pending(self) -> list[GaitEvent]:
        """Plate events whose foot the marker frames now tell (the others keep waiting, or
        are given up with a warning)."""
        keep, out = [], []
        for p in self._pending:
            if p.recording < self._mocap_recording:     # the markers moved on to a newer one
                self._warn(f'{p.plate}: contact event at {p.t:.3f} s not assigned to a foot '
                           '(the markers restarted first)')
                continue
            if p.recording > self._mocap_recording:     # the markers are still in the one before
                keep.append(p)
                continue
            if not self._frames or self._frames[-1][0] < p.t:
                # wait while the markers still come (a lagging node serves its streams out
                # of step); give up once they have been silent for window_s
                if self._plate_recording[p.plate] == p.recording and \
                        self._plates[p.plate].last[0] - p.t > self.window_s and \
                        self._clock() - self._last_frame_wall > self.window_s:
                    self._warn(f'{p.plate}: no marker frames at {p.t:.3f} s; event not '
                               'assigned to a foot (set plate_sides)')
                    continue
                keep.append(p)
                continue
            if p.t <= self._evicted_to:
                self._warn(f'{p.plate}: the marker frames at {p.t:.3f} s are gone (plates '
                           f'more than {MAX_STREAM_LAG_S:g} s behind); event not assigned to '
                           'a foot (set plate_sides)')
                continue
            side = self._side_near(p.cop, p.t)
            if side is None:
                self._warn(f'{p.plate}: contact event at {p.t:.3f} s not assigned to a foot '
                           '(no markers; set plate_sides)')
                continue
            out.append(GaitEvent(p.t, side, p.kind, 'force_plate', 1.0, p.plate))
        self._pending = keep
        return out

    def _side_near(self, cop_xy, t: float) -> str | None:
        """Foot whose heel-toe midpoint is nearest the CoP in the frame nearest time t."""
        if not self._frames or not all(math.isfinite(c) for c in cop_xy):
            return None
        _, pos = min(self._frames, key=lambda f: abs(f[0] - t))
        best, dist = None, math.inf
        for side, (i, j, _) in self._foot_idx.items():
            mid = 0.5 * (pos[i, :2] + pos[j, :2])
            d = float(np.hypot(mid[0] - cop_xy[0], mid[1] - cop_xy[1]))
            if d < dist:
                best, dist = side, d
        return best
