"""The phases inside one stance from marker heights: foot-flat, heel rise, toe-joint-off.
ROS-free; shared by the offline and the live detectors.

A heel marker sits on the back of the calcaneus: in loading response it dips as the foot
rotates flat and comes back up, and in flat foot it creeps up a few millimetres as the shank
rolls forward. Neither is heel rise. Each marker's own *plateau* is used instead: the
``PLATEAU_S`` window after heel strike in which that marker's height varies least (its
range, so a V-shaped dip, whose mean slope is zero, is not taken for flat).

- Heel rise, searched from foot-flat on (a heel marker also rises as the foot rolls flat
  over the heel, by a centimetre or more in a long heel rocker): the heel's height from its
  plateau until it has risen ``RISE_FIT_M`` above it is fitted by a hinge, level + creep (a
  line) and then a quadratic onset ``c * (t - t0)**2`` for t > t0 (a foot rotating about the metatarsal heads with a growing
  angular speed lifts the heel quadratically); ``t0`` is the heel-off, found to a tenth of
  a frame.
- Foot-flat: the forefoot marker (metatarsal head, else toe) coming down onto its own
  plateau level, extrapolated to that level (as heel strike is, see
  :func:`height_fits.transition`).
- Toe-joint-off: the metatarsal-head marker leaving its level after heel rise while the toe
  tip is still down (:func:`height_fits.lift_off`, as toe-off is).

Heights are [m], z up, in the recording's frame; times [s] in its clock.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .height_fits import transition
from .hinge import hinge_onset
from .signals import median, window_medians

PLATEAU_S = 0.1          # width of the window a plateau is found in [s]
RISE_FIT_M = 0.010       # the heel-rise fit ends once the heel is this far above its plateau


@dataclass(frozen=True)
class Plateau:
    start: int           # first sample of the window
    stop: int            # one past its last sample
    level: float         # median height in it [m]
    range_m: float       # max - min in it [m]


def _window_extreme(x: np.ndarray, width: int, op) -> np.ndarray:
    """``op`` (np.maximum or np.minimum) over each ``width``-sample window of x, by doubling:
    about 2 log2(width) whole-array calls instead of one reduction per window (NaN
    propagates, as in ``max``)."""
    span, m = 1, x
    while 2 * span <= width:
        m = op(m[:len(m) - span], m[span:])
        span *= 2
    n = len(x) - width + 1
    return op(m[:n], m[width - span:width - span + n])


def plateau_width(fs: float) -> int:
    """Samples in a ``PLATEAU_S`` window at ``fs`` [Hz] (at least 3)."""
    return max(3, int(round(PLATEAU_S * fs)))


def window_ranges(z: np.ndarray, width: int) -> np.ndarray:
    """max - min of each ``width``-sample window of z, indexed by the window's first sample
    (NaN for a window with a missing sample). A caller searching many stances of one
    signal computes this once and passes slices of it as ``ranges`` (the same values)."""
    x = np.asarray(z, float)
    return _window_extreme(x, width, np.maximum) - _window_extreme(x, width, np.minimum)


def _ranges(z: np.ndarray, i0: int, i1: int, width: int,
            ranges: np.ndarray | None = None) -> np.ndarray:
    """Ranges of the windows starting at i0 ... i1 - width (from ``ranges``, the
    :func:`window_ranges` of z, when given)."""
    if ranges is not None:
        return ranges[i0:i1 - width + 1]
    return window_ranges(z[i0:i1], width)


@dataclass(frozen=True)
class RiseWindow:
    """Where a heel rise was decided: the samples [plateau.start, decided] are fitted."""
    plateau: Plateau
    decided: int         # the sample at which the heel is ``rise_m`` above the plateau


def heel_rise(t, zh, i_from: int, i_to: int, fs: float, rise_m: float = RISE_FIT_M,
              flat_m: float | None = None,
              first_j: int = 0,
              ranges: np.ndarray | None = None) -> tuple[float, float, Plateau] | None:
    """Heel-off in samples [i_from, i_to): (time, confidence, the heel's plateau), or None
    when the heel does not rise ``rise_m`` above a plateau there.

    Causal: at each sample j the plateau is the flattest ``PLATEAU_S`` window ending by j
    (a plateau only if its range is within ``flat_m``, default ``rise_m / 4``: the bottom of
    a loading-response dip is a V, not flat); heel rise is decided at the first j where the
    heel is ``rise_m`` above it, and timed by the hinge fit from the plateau to j. A live
    detector that calls this on its past samples decides at the same frame, with the same
    time (``first_j``: the samples before it were checked already; ``ranges``: see
    :func:`window_ranges`). Offline, :func:`batched_phases.rise_windows` of every stance
    and one :func:`hinge.hinge_onsets` give the same answers."""
    w = rise_window(zh, i_from, i_to, fs, rise_m, flat_m, first_j, ranges)
    if w is None:
        return None
    s0, j = w.plateau.start, w.decided
    return rise_time(w, hinge_onset(t[s0:j + 1], np.asarray(zh, float)[s0:j + 1]), rise_m)


def rise_window(zh, i_from: int, i_to: int, fs: float, rise_m: float = RISE_FIT_M,
                flat_m: float | None = None, first_j: int = 0,
                ranges: np.ndarray | None = None) -> RiseWindow | None:
    """The plateau and the deciding sample of :func:`heel_rise` (same arguments), or None."""
    width = plateau_width(fs)
    flat_m = rise_m / 4 if flat_m is None else flat_m
    zh = np.asarray(zh, float)
    i_from, i_to = max(i_from, 0), min(i_to, len(zh))
    if i_to - i_from < width + 1:
        return None
    r = _ranges(zh, i_from, i_to, width, ranges)
    r = np.where(np.isfinite(r), r, np.inf)
    best = np.minimum.accumulate(r)                     # flattest window so far ...
    improved = np.concatenate(([True], r[1:] < best[:-1]))
    arg = np.maximum.accumulate(np.where(improved, np.arange(len(r)), 0))   # ... and where
    js = np.arange(max(i_from + width, first_j), i_to)
    k = np.minimum(js - width - i_from, len(r) - 1)      # the windows ending before j
    js, k = js[k >= 0], k[k >= 0]
    a = arg[k]                                  # non-decreasing: few distinct plateaus
    new = np.concatenate(([True], a[1:] != a[:-1]))
    level = window_medians(zh, i_from + a[new], width)[np.cumsum(new) - 1]
    hit = np.flatnonzero((best[k] <= flat_m) & (zh[js] - level >= rise_m))
    if not len(hit):
        return None
    j, b = int(js[hit[0]]), int(arg[k[hit[0]]])
    s0 = i_from + b
    return RiseWindow(Plateau(s0, s0 + width, float(level[hit[0]]), float(r[b])), j)


def rise_time(w: RiseWindow, fit: tuple[float, float] | None,
              rise_m: float = RISE_FIT_M) -> tuple[float, float, Plateau] | None:
    """:func:`heel_rise`'s answer from its window and the hinge fit over it."""
    if fit is None:
        return None
    t0, rms = fit
    conf = 1.0 if rms < 0.1 * rise_m else 0.8 if rms < 0.3 * rise_m else 0.5
    return t0, conf, w.plateau


def foot_flat(t, zf, i_from: int, i_to: int, fs: float, low: float, high: float,
              flat_m: float = RISE_FIT_M / 4,
              ranges: np.ndarray | None = None) -> tuple[float, float, Plateau] | None:
    """Foot-flat in samples [i_from, i_to): the forefoot marker heights ``zf`` come down
    onto their plateau, the first ``PLATEAU_S`` window after i_from whose range is within
    ``flat_m`` (causal: decided at the end of that window). The time is the descent's
    arrival at the plateau level, extrapolated as a heel strike's is
    (:func:`height_fits.transition`; the window start when the forefoot was already down).
    (time, confidence, plateau) or None. ``ranges``: see :func:`window_ranges`."""
    width = plateau_width(fs)
    zf = np.asarray(zf, float)
    i_from, i_to = max(i_from, 0), min(i_to, len(zf))
    if i_to - i_from < width:
        return None
    r = _ranges(zf, i_from, i_to, width, ranges)
    ok = np.flatnonzero(np.isfinite(r) & (r <= flat_m))
    if not len(ok):
        return None
    s0 = i_from + int(ok[0])
    level = median(zf[s0:s0 + width])
    p = Plateau(s0, s0 + width, level, float(r[ok[0]]))
    td = transition(t, zf - level, i_from, s0 + width, low, high, rising=False)
    if td is None or not t[i_from] <= td[0] <= t[s0 + width - 1]:
        return float(t[s0]), 0.5, p
    return td[0], td[1], p
