"""Lift-offs and touch-downs of many windows of one marker height signal at once: the
searches (first sample past a level, the run before it) as array operations over all
windows, the quadratic fit of each window's band (:func:`quad_root`) per window. ROS-free;
heights [m], times [s]. Offline finds every stance's lift-offs here; live finds one at a
time with :func:`height_fits.transition` and :func:`height_fits.lift_off` (plain code, a
hot path: a batch of one costs several times more). The two give the same answers, to the
bit: tested on random windows and on the detectors' own recordings.

A window is a row: its samples [start, stop) of ``z`` (indices into ``t`` and ``z``), the
contact level its heights are measured over, the frame period ``dt`` its caller
uses for the fit's plausibility range, and the samples [floor, ceil) the caller holds (a
fit may reach one sample before ``start``, never outside them).
"""
from __future__ import annotations

import numpy as np

from .height_fits import quad_root
from .signals import padded_rows


def _last_before(mask: np.ndarray, col: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Per row: one past the last column < j where ``mask`` holds, else 0 (a run's start)."""
    cand = mask & (col[None, :] < j[:, None])
    rev = cand.shape[1] - 1 - np.argmax(cand[:, ::-1], axis=1)
    return np.where(cand.any(axis=1), rev + 1, 0)


def transitions(t, z, starts, stops, levels, low: float, high: float, rising: bool,
                dts, floors, ceils) -> list[tuple[float, float] | None]:
    """:func:`height_fits.transition` of each row (see the module docstring): lift-off
    (rising) or touch-down time and confidence of heights ``z - level`` in [start, stop)."""
    t, z = np.asarray(t, float), np.asarray(z, float)
    levels = np.asarray(levels, float)
    a0 = np.maximum(np.asarray(starts, int), floors)
    b0 = np.minimum(np.asarray(stops, int), ceils)
    out: list[tuple[float, float] | None] = [None] * len(a0)
    live = np.flatnonzero(b0 - a0 >= 2)
    if not len(live):
        return out
    a0, b0, lev = a0[live], b0[live], levels[live]
    h, col = padded_rows(z, a0, b0 - a0)
    h = h - lev[:, None]                                 # NaN after each window
    rows = np.arange(len(live))
    if rising:
        m = h > high
        j = np.argmax(m, axis=1)
        has = m[rows, j]
        # the window ends before the rise passes `high` over this level: the band ends at
        # the last sample, if it is above `low`
        j = np.where(has, j, b0 - a0 - 1)
        ok = has | (h[rows, j] > low)
        lo = _last_before(~(h > low), col, j)
        ok &= ~((lo == 0) & (h[:, 0] > low))           # never near the ground in the window
        s0, s1 = a0 + lo, a0 + j + 1
        t_ref = t[np.where(lo > 0, s0 - 1, s0)]
        s0 = np.where(s1 - s0 < 3, np.maximum(a0, s1 - 3), s0)
    else:
        m = h <= low
        j = np.argmax(m, axis=1)
        ok = m[rows, j] & (j > 0)
        lo = _last_before(~(h <= high), col, j)
        s0, s1 = a0 + lo, a0 + j
        t_ref = t[a0 + j]
    for r in np.flatnonzero(ok).tolist():
        out[int(live[r])] = _fit(t, z, int(a0[r]), int(s0[r]), int(s1[r]), int(j[r]),
                                 float(lev[r]), float(t_ref[r]), low, rising,
                                 float(dts[live[r]]), int(floors[live[r]]))
    return out


def _fit(t, z, a0: int, s0: int, s1: int, j: int, level: float, t_ref: float, low: float,
         rising: bool, dt: float, floor: int) -> tuple[float, float] | None:
    """One row's quadratic fit of its band [s0, s1), extrapolated to zero height."""
    tt, hh = t[s0:s1], z[s0:s1] - level
    t0 = quad_root(tt, hh, t_ref)
    if t0 is None:
        # too few samples between the levels: interpolate the low crossing (rising: from
        # the last sample at or below `low` before the band, or the first searched one)
        if rising:
            below = np.flatnonzero(z[a0:s1 - 1] - level <= low)
            k = a0 + int(below[-1]) if len(below) else max(s0 - 1, floor)
        else:
            k = a0 + j - 1
        h0, h1 = z[k] - level, z[k + 1] - level
        t0 = t[k] + (low - h0) / (h1 - h0) * (t[k + 1] - t[k]) if h1 != h0 else t[k]
        return (float(t0), 0.5) if np.isfinite(t0) else None     # a missing sample there
    conf = 1.0 if len(tt) >= 4 else 0.8
    # a root far outside the fitted segment means the fit is not to be trusted; a lift may
    # go back to the frame before the first searched sample (where the rise starts: at a
    # high frame rate that is more than three frames before a fast rise's band)
    first = min(tt[0], t[a0] - dt) if rising else tt[0]
    if not (first - 3 * dt <= t0 <= tt[-1] + 3 * dt):
        return None
    return float(t0), conf


def lift_offs(t, z, starts, stops, low: float, high: float, dts, floors,
              ceils) -> list[tuple[float, float] | None]:
    """:func:`height_fits.lift_off` of each row [start, stop) of ``z``: the first rise of
    more than ``high`` above the running minimum, fitted from the level where that
    monotonic rise starts."""
    z = np.asarray(z, float)
    i0, i1 = np.asarray(starts, int), np.asarray(stops, int)
    out: list[tuple[float, float] | None] = [None] * len(i0)
    live = np.flatnonzero(i1 - i0 >= 3)
    if not len(live):
        return out
    seg, col = padded_rows(z, i0[live], i1[live] - i0[live])
    m = seg - np.fmin.accumulate(seg, axis=1) > high     # above the running minimum
    j = np.argmax(m, axis=1)
    rows = np.arange(len(live))
    ok = m[rows, j]
    # back to where the rise starts (the last step that does not rise)
    steps = np.concatenate([~(seg[:, 1:] - seg[:, :-1] > 0.0),
                            np.zeros((len(live), 1), bool)], axis=1)
    k = _last_before(steps, col, j)
    level = seg[rows, k]
    sel = np.flatnonzero(ok)
    got = transitions(t, z, i0[live][sel] + k[sel], i1[live][sel], level[sel], low, high,
                      True, np.asarray(dts, float)[live][sel], np.asarray(floors)[live][sel],
                      np.asarray(ceils)[live][sel])
    for r, g in zip(sel.tolist(), got):
        out[int(live[r])] = g
    return out
