"""Causal gait events of one foot from its marker heights, one frame at a time. ROS-free.
(Force-plate contacts, live: :class:`plate_stream.PlateStream`.)

:class:`FootStream` applies the offline rules (:mod:`events.offline`) to the past only.
Heights are low-passed by a causal 4th-order Butterworth (``event_cutoff_hz``); event times
are corrected by its low-frequency group delay.
- Heel strike: an impact is decided at the first frame within ``heel_rise_low_m`` of the
  contact level; a soft landing when the heel stops descending
  (:mod:`events.live_heel_strike`).
- Foot-flat: the forefoot markers' arrival on their stance level
  (:mod:`events.live_foot_flat`: the plateau rule until a stance has shown the level).
- Heel-off: the heel rising from its plateau after foot-flat (:func:`stance_phases.heel_rise`,
  decided at the frame it is ``RISE_FIT_M`` above it).
- Toe-joint-off / toe-off: at the frame the MTP / toe marker has risen ``heel_rise_high_m``
  above its minimum since heel-off, the time extrapolated back from the rise.

Contact levels: the lowest heights of the first ``learn_s``, then those of each stance (as
offline). Once the first levels are known, the frames of the learning window go through the
detectors at once: the events of a stance under way then are decided late (at the end of
learning) but timed as any other. The touch-down / lift levels and the impact speed start
fixed (``LIVE_*``) and, unless configured, are learnt from each stance and swing just ended
by the offline rules (:mod:`events.thresholds`; :mod:`events.live_levels`): the past only.
Times are the stream's stamps [s]; each ``push`` returns the events it decided.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy.signal import butter, group_delay, sos2tf

from .config import DetectionConfig
from .height_fits import lift_off
from .live_foot_flat import ForefootArrivals
from .live_heel_strike import HeelStrike
from .live_levels import LevelLearning
from .sos_stream import SosStream
from .stance_phases import RISE_FIT_M, heel_rise
from ..gait_event import GaitEvent
from ..io.marker_sets import recognise

LEARN_S = 1.0                        # default learning time [s] before live levels hold
LIVE_LOW_M = 0.002                   # touch-down / lift level over the contact height
LIVE_HIGH_M = 0.015                  # a lift has risen this far
LIVE_IMPACT_M_S = 0.5                # arriving faster than this at the low level: impact


class FootStream(HeelStrike, LevelLearning):
    """Causal marker events of one foot; see the module docstring."""

    KEEP_S = 4.0                            # samples kept for the fits [s]

    def __init__(self, side: str, cfg: DetectionConfig | None = None, learn_s: float = LEARN_S,
                 names: tuple[str, str] | None = None, mtp_name: str | None = None):
        """``names``: (heel, toe) marker names, as marker_sets.recognise chose them; the
        caller (the node) sets them from the first frame when not given. ``mtp_name``: the
        metatarsal-head marker, if the recording has one (frames then bring its height)."""
        cfg = cfg or DetectionConfig()
        # levels not configured start fixed (nothing of the trial is known yet) and are then
        # learnt from its past stances and swings
        self._learn_levels = cfg.heel_rise_low_m is None and cfg.heel_rise_high_m is None
        self._learn_impact = cfg.impact_speed_m_s is None
        cfg = replace(cfg, heel_rise_low_m=cfg.heel_rise_low_m or LIVE_LOW_M,
                      heel_rise_high_m=cfg.heel_rise_high_m or LIVE_HIGH_M,
                      impact_speed_m_s=cfg.impact_speed_m_s or LIVE_IMPACT_M_S)
        self.side, self.cfg, self.learn_s = side, cfg, learn_s
        self.heel_name, self.toe_name = names or (None, None)
        self.mtp_name = mtp_name
        self._raw: list[tuple[float, float, float, float]] = []  # until the rate is known
        self.t: list[float] = []                             # filtered samples
        self.zh: list[float] = []
        self.zt: list[float] = []
        self.zm: list[float] = []                            # MTP (NaN without one)
        self.fs = None                                       # frame rate [Hz]
        self.rh: list[float] = []                            # raw heel heights (noise)
        self.sos = None
        self.delay_s = 0.0                  # filter group delay subtracted from times
        self.levels = None                  # contact heights (heel, toe) [m]
        self.phase = None                   # 'swing', 'stance' (heel down), 'heel_up'
        self._i_phase = 0                   # sample where the phase began
        self._landed = None                 # index where a landing came near the ground
        self._stance_start = 0
        self._swing_start = None            # sample where the current swing began
        self._struck = False                # this stance began with a detected heel strike
        self._heel_was_down = False         # this stance's samples include the heel down
        self._flat = ForefootArrivals()     # foot-flat, and the forefoot's learnt levels
        self._tjo_done = False              # toe-joint-off decided in this stance

    # ---------------------------------------------------------------- input
    def push(self, t: float, heel_z: float, toe_z: float,
             mtp_z: float = math.nan) -> list[GaitEvent]:
        """One frame (heights in the lab frame, z up [m]); NaN frames are skipped (a NaN
        metatarsal head only without an MTP marker)."""
        if not (math.isfinite(heel_z) and math.isfinite(toe_z) and math.isfinite(t)):
            return []
        if self.mtp_name and not math.isfinite(mtp_z):
            return []
        if self.t and t <= self.t[-1] or self._raw and t <= self._raw[-1][0]:
            raise ValueError(f'{self.side}: frame stamp {t:.6f} s not after the previous one')
        if self.sos is None and self.cfg.event_cutoff_hz is not None:
            self._raw.append((t, heel_z, toe_z, mtp_z))
            if len(self._raw) < 5:
                return []
            self._start_filter()
            out = []
            for s in self._raw:
                out += self._sample(*s)
            self._raw = []
            return out
        return self._sample(t, heel_z, toe_z, mtp_z)

    def _start_filter(self) -> None:
        fs = self.fs = 1.0 / float(np.median(np.diff([s[0] for s in self._raw])))
        fc = min(self.cfg.event_cutoff_hz, 0.4 * fs)
        self.sos = butter(4, fc / (0.5 * fs), output='sos')
        self.delay_s = float(group_delay(sos2tf(self.sos), w=[1e-3])[1][0]) / fs
        first = np.nan_to_num(np.asarray(self._raw[0][1:], float))    # heel, toe, MTP
        self._stream = SosStream(self.sos, first)

    def _filter(self, heel_z: float, toe_z: float, mtp_z: float) -> tuple[float, ...]:
        """One frame's heel, toe and MTP heights through the filter, in one call."""
        if self.sos is None:
            return heel_z, toe_z, mtp_z
        y = self._stream.step([x if math.isfinite(x) else 0.0 for x in (heel_z, toe_z, mtp_z)])
        return y[0], y[1], y[2]

    # ---------------------------------------------------------------- detection
    def _sample(self, t: float, heel_z: float, toe_z: float,
                mtp_z: float = math.nan) -> list[GaitEvent]:
        self.t.append(t)
        zh, zt, zm = self._filter(heel_z, toe_z, mtp_z)
        self.zh.append(zh)
        self.zt.append(zt)
        self.zm.append(zm if self.mtp_name else math.nan)
        self.rh.append(heel_z)
        self._trim()
        n = len(self.t) - 1
        if self.levels is None:
            if t - self.t[0] < self.learn_s:
                return []
            # levels learnt: the learning window's frames go through the detectors now,
            # each as if it had just come (events there are decided late, stamped right)
            self.levels = (min(self.zh), min(self.zt))
            self._set_initial_phase(0)
            return [e for i in range(1, n + 1) for e in self._detect(i)]
        return self._detect(n)

    def _detect(self, n: int) -> list[GaitEvent]:
        """The events frame n (of the samples kept) decides, from frames 0..n only."""
        h = self.zh[n] - self.levels[0]
        out = []
        if self.phase == 'swing':
            out += self._touch_down(n, h, self.cfg.heel_rise_low_m)
        elif self.phase == 'stance':
            ff = self._foot_flat(n)
            out += ff
            ho = self._heel_rise(n, ff)
            if ho is not None:
                out.append(self._event(ho[0], 'heel_off', ho[1], self.heel_name))
                i_ho = int(np.searchsorted(self.t, ho[0]))
                self._learn_noise(i_ho)
                self._enter('heel_up', min(i_ho, n))     # toe lifts searched from heel-off
        elif self.phase == 'heel_up':
            if self.mtp_name and not self._tjo_done:
                lifted, tj = self._lift(self.zm, n)
                if lifted:
                    self._tjo_done = True
                    if tj is not None:
                        out.append(self._event(tj[0], 'toe_joint_off', tj[1], self.mtp_name))
            lifted, to = self._lift(self.zt, n)
            if lifted:
                if to is not None:
                    out.append(self._event(to[0], 'toe_off', to[1], self.toe_name))
                self._stance_levels(n)
                if self._struck:
                    self._flat.end_stance()
                self._enter('swing', n)
                self._swing_start = n
        return out

    def _lift(self, z: list[float], n: int):
        """(lifted, lift-off): whether heights ``z`` have risen ``heel_rise_high_m`` above
        their minimum since the phase began, and if so the lift-off (time, confidence) by
        :func:`events.lift_off` over those past samples (None if it finds none)."""
        seg = np.asarray(z[self._i_phase:n + 1])
        if n - self._i_phase < 2 or seg[-1] - seg.min() <= self.cfg.heel_rise_high_m:
            return False, None
        return True, lift_off(np.asarray(self.t), np.asarray(z), self._i_phase, n + 1,
                               self.cfg.heel_rise_low_m, self.cfg.heel_rise_high_m)

    def _heel_rise(self, n: int, ff: list[GaitEvent]):
        """Heel-off decided at frame n (:func:`stance_phases.heel_rise` on the phase's
        samples), or None. In a struck stance it is searched from foot-flat on, as offline:
        the heel marker also rises as the foot rolls flat over the heel (by up to 3 cm on
        the synthetic gaits). A stance whose forefoot never comes flat (its toe tip down
        and lifting again by ``heel_rise_high_m`` before a foot-flat) is searched from its
        heel strike, as offline when it finds no foot-flat."""
        a = self._i_phase                         # the phase's samples only (a hot path)
        first = n - a                             # the frames before were checked already
        if self._struck and not self._flat.said:
            toe = np.asarray(self.zt[self._stance_start:n + 1])
            hi = self.cfg.heel_rise_high_m
            down = np.flatnonzero(toe - self.levels[1] <= hi)      # the toe tip came down
            if not len(down) or toe[-1] - toe[down[0]:].min() <= hi:
                return None
            first = 0                             # no foot-flat: from the heel strike
            self._flat.close()
        elif ff:
            a = self._i_phase = max(a, int(np.searchsorted(self.t, ff[0].time_s
                                                            + self.delay_s)))
            first = 0
        # a plateau's level is a median of earlier samples, so no rise of RISE_FIT_M above
        # it before the heel is that far above their minimum: skip the fit
        if n <= a or (first and self.zh[n] - min(self.zh[a:n]) < RISE_FIT_M):
            return None
        return heel_rise(np.asarray(self.t[a:n + 1]), np.asarray(self.zh[a:n + 1]), 0,
                         n + 1 - a, self.fs or 100.0, first_j=first)

    def _foot_flat(self, n: int) -> list[GaitEvent]:
        """Foot-flat once every forefoot marker (MTP, toe) has arrived on its stance level
        (:class:`live_foot_flat.ForefootArrivals` on the samples since heel strike): the
        later of their arrivals, said once per stance."""
        markers = (('mtp', self.zm, self.mtp_name),) if self.mtp_name else ()
        markers += (('toe', self.zt, self.toe_name),)
        if not self._struck or self._flat.finished(k for k, _, _ in markers):
            return []
        a = self._stance_start                    # the stance's samples only (a hot path)
        ff = self._flat.push(np.asarray(self.t[a:n + 1]),
                             [(k, np.asarray(z[a:n + 1]), name) for k, z, name in markers],
                             self.fs or 100.0, self.cfg.heel_rise_low_m,
                             self.cfg.heel_rise_high_m)
        return [self._event(ff[0], 'foot_flat', ff[1], ff[2])] if ff else []

    def _event(self, t: float, kind: str, conf: float, marker: str) -> GaitEvent:
        return GaitEvent(float(t) - self.delay_s, self.side, kind, 'markers', float(conf),
                         marker)

    def _enter(self, phase: str, n: int) -> None:
        self.phase, self._i_phase = phase, n

    def _set_initial_phase(self, n: int) -> None:
        hi = self.cfg.heel_rise_high_m
        h, g = self.zh[n] - self.levels[0], self.zt[n] - self.levels[1]
        phase = 'stance' if h < hi else 'heel_up' if g < hi else 'swing'
        self._stance_start = n
        self._struck = False
        self._heel_was_down = phase == 'stance'
        self._enter(phase, n)

    def _trim(self) -> None:
        """Keep the last KEEP_S of samples (trimmed once they span twice that). Indices held
        by the state shift with them; a phase older than that (a subject standing still)
        continues from the oldest sample kept, so memory and work per frame stay bounded."""
        if self.t[-1] - self.t[0] <= 2 * self.KEEP_S:
            return
        k = int(np.searchsorted(self.t, self.t[-1] - self.KEEP_S))
        if k <= 0:
            return
        del self.t[:k], self.zh[:k], self.zt[:k], self.zm[:k], self.rh[:k]
        self._i_phase = max(self._i_phase - k, 0)
        self._stance_start = max(self._stance_start - k, 0)
        if self._landed is not None:
            self._landed = max(self._landed - k, 0)
        if self._swing_start is not None:
            self._swing_start = max(self._swing_start - k, 0)


def stream_markers(markers, cfg: DetectionConfig | None = None,
                   learn_s: float = LEARN_S) -> list[tuple[GaitEvent, int]]:
    """A recording's frames through both feet's :class:`FootStream`, one at a time, with the
    heel, toe and metatarsal-head markers recognised as the node recognises them: each
    event with the index of the frame that decided it."""
    c = recognise(markers.names)
    out = []
    for side in ('left', 'right'):
        fs = FootStream(side, cfg, learn_s, names=(c.heel[side], c.toe[side]),
                        mtp_name=c.mtp.get(side))
        heel = markers.marker(fs.heel_name)[:, 2]
        toe = markers.marker(fs.toe_name)[:, 2]
        mtp = markers.marker(fs.mtp_name)[:, 2] if fs.mtp_name else np.full(len(heel), np.nan)
        for i, t in enumerate(markers.t):
            out += [(e, i) for e in fs.push(float(t), float(heel[i]), float(toe[i]),
                                            float(mtp[i]))]
    return out
