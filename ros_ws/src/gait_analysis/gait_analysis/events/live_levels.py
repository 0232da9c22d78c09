"""What a live foot learns of the trial from its own past: contact levels from each stance
just ended, touch-down / lift levels from the heel's noise in flat foot, and the impact speed
from the swing a heel strike ends, each by the offline rule (:mod:`events.thresholds`,
:mod:`events.height_fits`). ROS-free; a mixin of :class:`events.live.FootStream`, whose
sample buffers (``t`` [s], filtered heights ``zh``, ``zt`` and raw heel heights ``rh`` [m])
it reads. Nothing configured is overwritten.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .height_fits import heel_strike_level
from .signals import noise_sigma, percentile
from .thresholds import impact_speed_from, levels_from_noise


class LevelLearning:
    """Levels of :class:`events.live.FootStream` learnt from its past stances and swings."""

    def _stance_levels(self, n: int) -> None:
        """Contact levels from a stance just ended: a whole one (heel strike to toe-off), or
        the first, begun before the levels were known, if its heel was still down then
        (else its heel samples are all lifted)."""
        a = self._stance_start
        if self._heel_was_down and n - a >= 3:
            # the heel's: its lowest around the strike, as offline (a calcaneus marker sits
            # lower while the foot is pitched toes-up than in flat foot)
            k = min(int(np.searchsorted(self.t, self.t[a] + 0.2)), n + 1)
            heel = heel_strike_level(np.asarray(self.zh[max(a - 2, 0):max(k, a + 1)]),
                                     percentile(np.asarray(self.zh[a:n + 1]), 10),
                                     self.cfg.heel_rise_low_m)
            self.levels = (heel, percentile(np.asarray(self.zt[a:n + 1]), 10))

    def _learn_noise(self, n: int) -> None:
        """Touch-down / lift levels (unless configured) from the raw heel heights of the
        stance so far, heel strike to heel-off, where the heel is still, by the offline
        rule (:func:`levels_from_noise`)."""
        a = self._stance_start
        if not (self._learn_levels and self._struck and n - a > 6):
            return
        sig = noise_sigma(np.asarray(self.rh[a:n + 1]))
        if math.isfinite(sig):
            low, high = levels_from_noise(sig)
            self.cfg = replace(self.cfg, heel_rise_low_m=low, heel_rise_high_m=high)

    def _swing_impact(self, n: int) -> None:
        """Impact speed from the swing that this heel strike ends (unless configured), by
        the offline rule (:func:`impact_speed_from` its heel's peak descent speed)."""
        a = self._swing_start
        self._swing_start = None
        if not self._learn_impact or a is None or n - a < 3:
            return
        tt, zz = np.asarray(self.t[a:n + 1]), np.asarray(self.zh[a:n + 1])
        peak = -float(np.min(np.diff(zz) / np.diff(tt)))
        if math.isfinite(peak) and peak > 0:
            self.cfg = replace(self.cfg, impact_speed_m_s=impact_speed_from(peak))
