"""Live heel strike of one foot: the swing's end decided from the past frames only. ROS-free;
a mixin of :class:`events.live.FootStream` (its buffers ``t`` [s] and filtered heel heights
``zh`` [m] over the contact level ``levels[0]``).

An impact (the heel entering the last ``heel_rise_low_m`` faster than the impact speed) is
extrapolated at once (:func:`height_fits.impact_time`); a soft landing is decided at the frame
the heel, near the ground, stops descending (its backward-difference velocity crossing zero).
"""
from __future__ import annotations

import numpy as np

from .height_fits import impact_time
from .signals import crossings
from ..gait_event import GaitEvent


class HeelStrike:
    """Heel strike of :class:`events.live.FootStream`; see the module docstring."""

    def _touch_down(self, n: int, h: float, low: float) -> list[GaitEvent]:
        """Heel strike: an impact into the last ``low`` metres is extrapolated at once;
        otherwise, once the heel is within ``heel_rise_high_m`` of its contact level (a
        level learnt from earlier stances, so a looser band than offline), the moment it
        stops descending."""
        t, zh = self.t, self.zh
        if n - self._i_phase < 2:
            return []
        h_prev = zh[n - 1] - self.levels[0]
        if h <= low < h_prev:                      # entering the last ``low`` metres
            t0 = impact_time(t[n - 1], t[n], h_prev, h, self.cfg.impact_speed_m_s)
            if t0 is not None:
                return self._strike(t0, 0.9, n)
        if self._landed is None:
            if h > self.cfg.heel_rise_high_m:
                return []
            self._landed = n                           # near the ground: wait for the stop
        j = self._landed
        # heel vertical velocity by backward differences, which belong half a frame back
        tt, zz = np.asarray(t[max(j - 4, 0):n + 1]), np.asarray(zh[max(j - 4, 0):n + 1])
        dt = np.diff(tt)
        c = crossings(tt[1:] - 0.5 * dt, np.diff(zz) / dt, 0.0, True)
        if len(c):
            return self._strike(float(c[0]), 0.9, n)
        if t[n] - t[j] > 0.2:
            return self._strike(t[j], 0.4, n)
        return []

    def _strike(self, t0: float, conf: float, n: int) -> list[GaitEvent]:
        self._landed = None
        self._swing_impact(n)
        i_hs = int(np.searchsorted(self.t, t0))
        self._stance_start = min(i_hs, n)
        self._struck = self._heel_was_down = True
        self._flat.start_stance()
        self._tjo_done = False
        self._enter('stance', min(i_hs + 2, n))          # heel-off searched after it, as offline
        return [self._event(t0, 'heel_strike', conf, self.heel_name)]
