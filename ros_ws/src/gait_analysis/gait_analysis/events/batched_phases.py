"""The stance phases of every stance of one marker signal at once, for the offline
detector: :func:`foot_flats` and :func:`rise_windows` give each stance what
:func:`stance_phases.foot_flat` and :func:`stance_phases.rise_window` give on that stance's
own samples (tested to the bit), in a few array operations over all stances instead of a
few dozen per stance. ROS-free; heights [m], times [s]; sample indices into the whole
signal.

A stance is a row: its samples [start, stop), the samples [floor, ceil) its caller's window
holds, and (foot-flat) that window's frame period ``dt``.
"""
from __future__ import annotations

import numpy as np

from .signals import window_medians
from .stance_phases import RISE_FIT_M, Plateau, RiseWindow, plateau_width
from .transitions import transitions


def foot_flats(t, zf, starts, stops, fs: float, low: float, high: float, ranges: np.ndarray,
               floors, ceils, dts,
               flat_m: float = RISE_FIT_M / 4) -> list[tuple[float, float, Plateau] | None]:
    """Foot-flat (time, confidence, plateau) of each row of ``zf``, or None; ``ranges`` is
    its :func:`stance_phases.window_ranges`."""
    width = plateau_width(fs)
    zf = np.asarray(zf, float)
    a = np.maximum(np.asarray(starts, int), floors)
    b = np.minimum(np.asarray(stops, int), ceils)
    out: list[tuple[float, float, Plateau] | None] = [None] * len(a)
    flat = np.flatnonzero(np.isfinite(ranges) & (ranges <= flat_m))   # windows flat enough
    k = np.searchsorted(flat, a)
    s0 = flat[np.minimum(k, len(flat) - 1)] if len(flat) else a
    ok = (b - a >= width) & (k < len(flat)) & (s0 <= b - width)
    rows = np.flatnonzero(ok)
    if not len(rows):
        return out
    s0 = s0[rows]
    level = window_medians(zf, s0, width)
    td = transitions(t, zf, a[rows], s0 + width, level, low, high, False,
                     np.asarray(dts)[rows], np.asarray(floors)[rows], np.asarray(ceils)[rows])
    for r, s, lv, d in zip(rows.tolist(), s0.tolist(), level.tolist(), td):
        p = Plateau(s, s + width, lv, float(ranges[s]))
        if d is None or not t[a[r]] <= d[0] <= t[s + width - 1]:
            out[r] = (float(t[s]), 0.5, p)
        else:
            out[r] = (d[0], d[1], p)
    return out


def rise_windows(zh, starts, stops, fs: float, ranges: np.ndarray, floors, ceils,
                 rise_m: float = RISE_FIT_M,
                 flat_m: float | None = None) -> list[RiseWindow | None]:
    """The heel-rise window of each row of ``zh``, or None; ``ranges`` is its
    :func:`stance_phases.window_ranges`."""
    width = plateau_width(fs)
    flat_m = rise_m / 4 if flat_m is None else flat_m
    zh = np.asarray(zh, float)
    a = np.maximum(np.asarray(starts, int), floors)
    b = np.minimum(np.asarray(stops, int), ceils)
    out: list[RiseWindow | None] = [None] * len(a)
    rows = np.flatnonzero(b - a >= width + 1)
    if not len(rows):
        return out
    a, n = a[rows], b[rows] - a[rows] - width + 1          # windows per row
    col = np.arange(int(n.max()))
    inside = col[None, :] < n[:, None]
    r = ranges[np.minimum(a[:, None] + col[None, :], len(ranges) - 1)]
    r = np.where(inside & np.isfinite(r), r, np.inf)
    best = np.minimum.accumulate(r, axis=1)              # flattest window so far ...
    improved = np.concatenate([np.ones((len(a), 1), bool), r[:, 1:] < best[:, :-1]], axis=1)
    arg = np.maximum.accumulate(np.where(improved, col[None, :], 0), axis=1)   # ... where
    # sample j = a + width + k is judged against the windows that end before it (k < n - 1)
    k_ok = col[None, :] < (n - 1)[:, None]
    starts_abs = a[:, None] + arg                        # each plateau's first sample
    uniq, back = np.unique(starts_abs[k_ok], return_inverse=True)
    level = np.full(arg.shape, np.nan)
    level[k_ok] = window_medians(zh, uniq, width)[back]
    js = np.minimum(a[:, None] + width + col[None, :], len(zh) - 1)
    hit = k_ok & (best <= flat_m) & (zh[js] - level >= rise_m)
    first = np.argmax(hit, axis=1)
    for i in np.flatnonzero(hit.any(axis=1)).tolist():
        k = int(first[i])
        s0 = int(a[i] + arg[i, k])
        out[int(rows[i])] = RiseWindow(Plateau(s0, s0 + width, float(level[i, k]),
                                               float(r[i, arg[i, k]])), int(js[i, k]))
    return out
