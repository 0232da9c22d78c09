"""Foot-flat decided live: each forefoot marker's arrival on its stance level. ROS-free.

The plateau rule (:func:`stance_phases.foot_flat`, offline) needs a whole flat window
(``PLATEAU_S``) after the arrival, so a stream that only runs it decides about 0.1 s after
the foot is flat, late for a controller whose next domain starts there. Once a stance has
shown a forefoot marker's plateau level, later stances decide at the frame that marker
comes within the touch-down level ``low`` of it. The arrival time comes from the same fit
the plateau rule uses (the descent extrapolated to the level, :func:`height_fits.transition`).
Until a marker's level is known (the stream's first stance), or when it does not come down
to it (a stance that lands higher), the plateau rule decides.

Heights [m], z up, in the stream's frame; times [s] in its clock.
"""
from __future__ import annotations

import numpy as np

from .height_fits import transition
from .stance_phases import foot_flat


class ForefootArrivals:
    """Foot-flat of one foot, stance by stance: the later of its forefoot markers' arrivals,
    said once per stance. Call :meth:`start_stance` at heel strike, :meth:`push` every frame
    of the stance, :meth:`end_stance` at toe-off (it learns the levels seen)."""

    def __init__(self):
        self.levels: dict[str, float] = {}        # marker key -> plateau level [m]
        self._plateau: dict[str, float] = {}      # plateau levels found in this stance
        self._arrived: dict[str, tuple[float, float, str]] = {}
        self.said = False

    def start_stance(self) -> None:
        self._plateau, self._arrived, self.said = {}, {}, False

    def end_stance(self) -> None:
        self.levels.update(self._plateau)

    def close(self) -> None:
        """No foot-flat in this stance: nothing more is said until the next one."""
        self.said = True

    def finished(self, keys) -> bool:
        """Foot-flat said and every marker of ``keys`` has shown its plateau: nothing left
        to do in this stance."""
        return self.said and all(k in self._plateau for k in keys)

    def push(self, t: np.ndarray, markers, fs: float, low: float,
             high: float) -> tuple[float, float, str] | None:
        """``t``: the stance's stamps so far; ``markers``: (key, heights over ``t``, name)
        of each forefoot marker. (time, confidence, deciding marker) at the frame every
        marker has arrived, once per stance; else None."""
        for key, z, name in markers:
            if key not in self._plateau:
                ff = foot_flat(t, z, 0, len(z), fs, low, high)
                if ff is not None:
                    self._plateau[key] = ff[2].level
                    self._arrived.setdefault(key, (ff[0], ff[1], name))
            if key not in self._arrived and key in self.levels:
                a = arrival(t, z, self.levels[key], low, high)
                if a is not None:
                    self._arrived[key] = (a[0], a[1], name)
        if self.said or len(self._arrived) < len(markers):
            return None
        self.said = True
        return max(self._arrived.values(), key=lambda v: v[0])


def arrival(t: np.ndarray, z: np.ndarray, level: float, low: float,
            high: float) -> tuple[float, float] | None:
    """(time, confidence) of heights ``z`` coming down within ``low`` of ``level``, once the
    stamps ``t`` reach that time (a fit may put the arrival between the last two frames);
    None before, or when ``z`` starts within ``low`` (down since the first sample: the
    plateau rule times that)."""
    h = np.asarray(z, float) - level
    down = np.flatnonzero(h <= low)
    if len(h) < 3 or not len(down) or down[0] == 0:
        return None
    td = transition(t, h, 0, len(h), low, high, rising=False)   # fits the samples to down[0]
    if td is None or not t[0] <= td[0] <= t[-1]:
        return None
    return td
