"""Per-stride spatiotemporal parameters from gait events (and heel positions if known).

A stride of one side runs from its heel strike to its next heel strike. Within it:
stance = toe-off - heel strike, swing = next heel strike - toe-off, heel-off timing =
(heel-off - heel strike) / stride time. Stride length is the forward travel of that side's
heel between its two heel strikes [m]; step length is the forward distance from the other
heel to this heel at this side's opening heel strike [m]; speed = stride length / stride time
[m/s]. Times [s].
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Callable, Iterable

import numpy as np

from ..gait_event import GaitEvent

#: heel_x(side, time_s) -> forward heel position [m], or None when markers are unknown.
HeelPosition = Callable[[str, float], float]


@dataclass(frozen=True)
class Stride:
    side: str
    t_start_s: float          # heel strike opening the stride
    t_end_s: float            # next heel strike of the same side
    stride_time_s: float
    stance_time_s: float
    swing_time_s: float
    stance_percent: float
    heel_off_percent: float   # NaN if no heel-off was seen in the stance
    stride_length_m: float    # NaN without heel positions
    step_length_m: float      # NaN without heel positions
    speed_m_s: float          # NaN without heel positions

    def to_dict(self) -> dict:
        return asdict(self)


def _first(times: np.ndarray, lo: float, hi: float) -> float:
    sel = times[(times > lo) & (times < hi)]
    return float(sel[0]) if len(sel) else math.nan


SOURCE_PRIORITY = {'force_plate': 0, 'simulation': 1, 'markers': 2}


def merge_sources(events: Iterable[GaitEvent], window_s: float = 0.06) -> list[GaitEvent]:
    """One event per side, type and moment: where sources report the same event within
    ``window_s``, keep the most direct one (force plate, then simulation, then markers)."""
    kept: list[GaitEvent] = []
    for e in sorted(events, key=lambda e: (SOURCE_PRIORITY.get(e.source, 9), e.time_s)):
        if not any(k.side == e.side and k.type == e.type and abs(k.time_s - e.time_s) < window_s
                   for k in kept):
            kept.append(e)
    return sorted(kept)


def strides(events: Iterable[GaitEvent], heel_x: HeelPosition | None = None,
            max_stride_s: float = 3.0) -> list[Stride]:
    """Strides of both sides, in time order. Incomplete strides are skipped.

    Events from several sources are merged first (:func:`merge_sources`). A stride longer
    than ``max_stride_s`` (a gap in the recording) or without a toe-off between its heel
    strikes is not a stride and is skipped.
    """
    evs = merge_sources(events)
    out: list[Stride] = []
    for side in ('left', 'right'):
        hs = np.array([e.time_s for e in evs if e.side == side and e.type == 'heel_strike'])
        to = np.array([e.time_s for e in evs if e.side == side and e.type == 'toe_off'])
        ho = np.array([e.time_s for e in evs if e.side == side and e.type == 'heel_off'])
        for t0, t1 in zip(hs[:-1], hs[1:]):
            dur = t1 - t0
            if dur <= 0 or dur > max_stride_s:
                continue
            t_to = _first(to, t0, t1)
            if math.isnan(t_to):
                continue
            t_ho = _first(ho, t0, t_to)
            length = step = math.nan
            if heel_x is not None:
                other = 'right' if side == 'left' else 'left'
                x0, x1, xo = heel_x(side, t0), heel_x(side, t1), heel_x(other, t0)
                if x0 is not None and x1 is not None:
                    length = abs(float(x1) - float(x0))
                if x0 is not None and xo is not None:
                    step = abs(float(x0) - float(xo))
            out.append(Stride(
                side=side, t_start_s=float(t0), t_end_s=float(t1), stride_time_s=float(dur),
                stance_time_s=t_to - t0, swing_time_s=t1 - t_to,
                stance_percent=100.0 * (t_to - t0) / dur,
                heel_off_percent=100.0 * (t_ho - t0) / dur if not math.isnan(t_ho) else math.nan,
                stride_length_m=length, step_length_m=step,
                speed_m_s=length / dur if not math.isnan(length) else math.nan))
    return sorted(out, key=lambda s: s.t_end_s)


def summarize(items: list[Stride]) -> dict[str, dict[str, float]]:
    """Mean and sample SD (NaN-aware) of each parameter over strides, plus the count."""
    keys = ['stride_time_s', 'stance_time_s', 'swing_time_s', 'stance_percent',
            'heel_off_percent', 'stride_length_m', 'step_length_m', 'speed_m_s']
    out: dict[str, dict[str, float]] = {}
    for k in keys:
        x = np.array([getattr(s, k) for s in items], dtype=float)
        x = x[np.isfinite(x)]
        out[k] = {'mean': float(x.mean()) if len(x) else math.nan,
                  'sd': float(x.std(ddof=1)) if len(x) > 1 else math.nan,
                  'n': int(len(x))}
    return out
