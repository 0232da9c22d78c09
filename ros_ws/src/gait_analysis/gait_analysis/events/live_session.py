"""Live detection over one mocap stream and several force plates, one message at a time.
ROS-free: the ``gait_events`` node only turns messages into calls of :class:`LiveSession`.

- Marker frames go through one :class:`FootStream` per foot (heel, toe and MTP heights,
  markers recognised from the first frame's names unless configured).
- Plate samples go through one :class:`PlateStream` per plate name. A contact event of a
  plate with a configured side is returned at once; otherwise it waits for a marker frame at
  its time and goes to the foot whose heel-toe midpoint lies nearest the centre of pressure
  (:mod:`events.plate_assignment`).
- A stamp more than ``NEW_RECORDING_S`` before the previous one of its source is a new
  recording (a replayed or looped bag, a restarted mocap system): that source's detectors
  start afresh. Sources restart on their own because a lagging node serves its streams out
  of time order; a plate event waits for the marker frames of its own recording.
- Marker frames of the last ``window_s`` before the slowest plate stream are kept (at most
  ``MAX_STREAM_LAG_S`` of lag).

Times are the streams' stamps [s]; positions in the lab frame, z up [m]. Bad input is
reported through ``log(level, text)`` (``level`` 'info' or 'warning'; repeated warnings of
one kind at most once per ``THROTTLE_S`` of ``clock``) and never raises.
"""
from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Sequence

import numpy as np

from .config import DetectionConfig
from .live import FootStream
from .plate_assignment import MAX_STREAM_LAG_S, PlateAssignment, PendingEvent
from .plate_stream import PlateStream
from ..gait_event import GaitEvent
from ..io.marker_sets import MarkerSetError, recognise

NEW_RECORDING_S = 1.0  # a stamp this far back starts a new recording (less: out of order)
MAX_PLATES = 16        # distinct plate names kept (a stream of new names is not unbounded state)
MAX_PENDING = 256      # plate events waiting for marker frames to tell the foot
THROTTLE_S = 1.0       # a repeated warning of one kind at most this often [s of clock]
SIDES = ('left', 'right')

Log = Callable[[str, str], None]


class LiveSession(PlateAssignment):
    """Causal gait events of one live session; see the module docstring."""

    def __init__(self, cfg: DetectionConfig, learn_s: float, window_s: float, log: Log,
                 clock: Callable[[], float] = time.monotonic):
        self.cfg, self.learn_s, self.window_s = cfg, learn_s, window_s
        self._log, self._clock = log, clock
        self._said: dict[str, float] = {}       # warning kind -> clock time last said
        self._plates: dict[str, PlateStream] = {}
        self._plate_recording: dict[str, int] = {}
        self._pending: list[PendingEvent] = []
        self._ignored_plates: set[str] = set()
        self._mocap_recording = 0
        self._reset_markers()

    # ---------------------------------------------------------------- logging
    def _warn(self, text: str, kind: str | None = None) -> None:
        """Warn; with ``kind``, at most once per THROTTLE_S for that kind."""
        if kind is not None:
            now = self._clock()
            if now - self._said.get(kind, -math.inf) < THROTTLE_S:
                return
            self._said[kind] = now
        self._log('warning', text)

    # ---------------------------------------------------------------- markers
    def _reset_markers(self) -> None:
        """Fresh marker detectors (the plates keep theirs)."""
        self._frames: deque[tuple[float, np.ndarray]] = deque()
        self._names: list[str] | None = None
        self._last_frame_t = -math.inf
        self._last_frame_wall = -math.inf       # clock time the last frame came [s]
        self._evicted_to = -math.inf            # stamp of the newest frame dropped [s]
        self._feet = {side: FootStream(side, self.cfg, self.learn_s) for side in SIDES}
        # side -> (heel, toe, MTP or None) rows of the first frame's names, once chosen
        self._foot_idx: dict[str, tuple[int, int, int | None]] = {}

    def on_frame(self, t: float, names: Sequence[str], xyz: np.ndarray) -> list[GaitEvent]:
        """One marker frame: names and their positions (n, 3) [m]; the events it decides
        (plate events waiting for it included)."""
        xyz = np.asarray(xyz, dtype=float).reshape(-1, 3) if len(xyz) else np.empty((0, 3))
        if len(xyz) != len(names):
            self._warn('marker frame with names/positions of different length; ignored',
                       'frame_length')
            return []
        if not names:
            self._warn('empty marker frame; ignored', 'frame_empty')
            return []
        if self._last_frame_t - NEW_RECORDING_S <= t <= self._last_frame_t:
            self._warn(f'mocap stamp {t:.6f} s not after the previous frame; ignored',
                       'frame_order')
            return []
        if t < self._last_frame_t:
            self._warn(f'mocap stamp {t:.3f} s before the previous frame '
                       f'({self._last_frame_t:.3f} s): a new recording, marker detectors '
                       'restarted')
            self._reset_markers()
            self._mocap_recording += 1
        if self._names is None:
            self._names = list(names)
            self._foot_idx = self._foot_indices()
        pos = np.full((len(self._names), 3), np.nan)
        idx = {n: k for k, n in enumerate(names)}
        for j, n in enumerate(self._names):
            if n in idx:
                pos[j] = xyz[idx[n]]
        self._last_frame_t = t
        self._last_frame_wall = self._clock()
        self._frames.append((t, pos))
        self._evict_frames(t)
        out = self._assign_pending() if self._pending else []
        return out + self._marker_events(t, pos)

    def _evict_frames(self, t: float) -> None:
        """Drop frames older than window_s before the slowest stream that may still ask for
        them: the plates of this recording lag the markers when the node is behind (its
        streams are taken in turn, the 100 Hz markers catch up before the 1 kHz plates)."""
        horizon = t
        for name, ps in self._plates.items():
            if ps.last is not None and self._plate_recording[name] == self._mocap_recording:
                horizon = min(horizon, ps.last[0])
        horizon = max(horizon, t - MAX_STREAM_LAG_S) - self.window_s
        while self._frames and self._frames[0][0] < horizon:
            self._evicted_to = self._frames.popleft()[0]

    def _choose_markers(self) -> None:
        """Heel and toe markers of each foot from the first frame's names (recognised unless
        configured); said once in the log."""
        try:
            choice = recognise(self._names, self.cfg.heel, self.cfg.toe, self.cfg.pelvis)
        except MarkerSetError as exc:
            self._warn(f'no marker events: {exc}')
            return
        for side, fs in self._feet.items():
            fs.heel_name, fs.toe_name = choice.heel[side], choice.toe[side]
            fs.mtp_name = choice.mtp.get(side)
        self._log('info', choice.describe())
        if choice.missing_mtp():
            self._warn(choice.missing_mtp())

    def _foot_indices(self) -> dict[str, tuple[int, int, int | None]]:
        """Rows of each foot's heel, toe and MTP markers in the first frame's names (feet
        without their heel or toe marker are left out, and said so)."""
        self._choose_markers()
        idx = {}
        for side, fs in self._feet.items():
            if fs.heel_name in self._names and fs.toe_name in self._names:
                idx[side] = (self._names.index(fs.heel_name), self._names.index(fs.toe_name),
                             self._names.index(fs.mtp_name)
                             if fs.mtp_name in self._names else None)
            else:
                self._warn(f'{side}: no {fs.heel_name} / {fs.toe_name} markers; no marker '
                           'events for that foot')
        return idx

    def _marker_events(self, t: float, pos: np.ndarray) -> list[GaitEvent]:
        """Push the frame's heel, toe and MTP heights through each foot's causal detector."""
        out: list[GaitEvent] = []
        for side, (i, j, k) in self._foot_idx.items():
            mtp = float(pos[k, 2]) if k is not None else math.nan
            out += self._feet[side].push(t, float(pos[i, 2]), float(pos[j, 2]), mtp)
        # in time order across the feet (the frame ending the learning second decides the
        # events of both feet's learning windows at once)
        out.sort(key=lambda e: e.time_s)
        return out

    # ---------------------------------------------------------------- plates
    def _new_plate(self, name: str) -> PlateStream:
        return PlateStream(name, self.cfg.contact_on_n, self.cfg.contact_off_n,
                           self.cfg.min_flight_s)

    def on_plate(self, name: str, t: float, fz: float,
                 cop_xy: tuple[float, float]) -> list[GaitEvent]:
        """One plate sample: vertical force [N] and centre of pressure (lab x, y) [m]; the
        contact events it decides whose foot is known."""
        if name not in self._plates and len(self._plates) >= MAX_PLATES:
            if name not in self._ignored_plates and len(self._ignored_plates) < MAX_PLATES:
                self._ignored_plates.add(name)
                self._warn(f'more than {MAX_PLATES} plate names; samples of {name!r} (and '
                           'later new names) ignored')
            return []
        ps = self._plates.get(name)
        if ps is None:
            ps = self._plates[name] = self._new_plate(name)
            self._plate_recording.setdefault(name, 0)
        if ps.last is not None and t < ps.last[0] - NEW_RECORDING_S:
            self._warn(f'{name}: stamp {t:.3f} s before the previous sample '
                       f'({ps.last[0]:.3f} s): a new recording, plate detector restarted')
            ps = self._plates[name] = self._new_plate(name)
            self._plate_recording[name] += 1
        if ps.last is not None and ps.period and t - ps.last[0] > 5 * ps.period:
            self._warn(f'{name}: {1e3 * (t - ps.last[0]):.1f} ms without samples before '
                       f'{t:.3f} s (dropped?)', f'gap {name}')
        try:
            crossed = ps.push(t, float(fz), cop_xy)
        except ValueError as exc:
            self._warn(f'{exc}; sample ignored', f'order {name}')
            return []
        out: list[GaitEvent] = []
        for kind, tc in crossed:
            side = self.cfg.plate_sides.get(name)
            if side is not None:
                out.append(GaitEvent(tc, side, kind, 'force_plate', 1.0, name))
                continue
            if len(self._pending) >= MAX_PENDING:      # the foot is told by the markers at tc
                dropped = self._pending.pop(0)
                self._warn(f'{dropped.plate}: contact event at {dropped.t:.3f} s not assigned '
                           'to a foot (no marker frames came; set plate_sides)', 'pending')
            self._pending.append(PendingEvent(kind, tc, name, ps.cop, self._plate_recording[name]))
        return out + self._assign_pending()
