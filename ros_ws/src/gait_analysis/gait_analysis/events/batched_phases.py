"""The stance phases of every stance of one marker signal at once, for the offline
detector: :func:`heel_strikes`, :func:`foot_flats` and :func:`rise_windows` give each
stance what :func:`height_fits.touch_down`, :func:`stance_phases.foot_flat` and
:func:`stance_phases.rise_window` give on that stance's own samples (tested to the bit), in
a few array operations over all stances instead of a few dozen per stance. ROS-free;
heights [m], times [s]; sample indices into the whole signal.

A stance is a row: its samples [start, stop), the samples [floor, ceil) its caller's window
holds, and (foot-flat) that window's frame period ``dt``.
"""
from __future__ import annotations

import numpy as np

from .signals import crossings, padded_rows, window_medians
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
    r, col = padded_rows(ranges, a, n, np.inf)
    r = np.where(np.isfinite(r), r, np.inf)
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


def percentiles(z: np.ndarray, starts, stops, q: float) -> np.ndarray:
    """:func:`signals.percentile` of each row ``z[start:stop]`` (NaN-skipping, linear; NaN
    for a row without a finite sample), the same values to the bit."""
    a = np.asarray(starts, int)
    x, col = padded_rows(z, a, np.asarray(stops, int) - a, np.inf)
    if not len(col):
        return np.full(len(a), np.nan)
    x = np.where(np.isfinite(x), x, np.inf)
    x.sort(axis=1)
    n = np.isfinite(x).sum(axis=1)
    pos = q / 100.0 * (n - 1)
    k = pos.astype(int)
    rows, last = np.arange(len(a)), len(col) - 1
    lo, hi = x[rows, np.clip(k, 0, last)], x[rows, np.clip(k + 1, 0, last)]
    top = x[rows, np.clip(n - 1, 0, last)]
    with np.errstate(invalid='ignore'):                 # rows past their samples: inf - inf
        out = np.where(k + 1 >= n, top, lo + (pos - k) * (hi - lo))
    return np.where(n > 0, out, np.nan)


def heel_strikes(t, zh, vz, i_a, i_b, w0, w1, struck, win: int, low: float,
                 impact_speed: float) -> tuple[np.ndarray, list[tuple[float, float] | None]]:
    """Each stance's heel stance level (10th percentile of the heel height over [i_a,
    i_b)) and heel strike (:func:`height_fits.touch_down` onto
    :func:`height_fits.heel_strike_level`, searched within ``win`` samples of i_a and
    inside [w0, w1); None where not ``struck``): what the single-stance calls give."""
    i_a, w0, w1 = np.asarray(i_a, int), np.asarray(w0, int), np.asarray(w1, int)
    out: list[tuple[float, float] | None] = [None] * len(i_a)
    base = percentiles(zh, i_a, i_b, 10)
    if not len(i_a):
        return base, out
    # the lowest heel height around the strike, when clearly below the stance level
    n0, n1 = np.maximum(i_a - win, w0), np.minimum(i_a + win, w1)
    lowest = np.fmin.reduce(padded_rows(zh, n0, n1 - n0, np.inf)[0], axis=1, initial=np.inf)
    level = np.where((n1 > n0) & (base - lowest > low), lowest, base)
    # touch-down: the first sample at or below `low` over that level (NaN after a window)
    s0, s1 = np.maximum(i_a - win, w0 + 1), np.minimum(i_a + win, w1)
    below = padded_rows(zh, s0, s1 - s0)[0] - level[:, None] <= low
    found = below.any(axis=1) & np.asarray(struck, bool)
    j = s0 + np.argmax(below, axis=1)
    jm = np.maximum(j - 1, 0)
    h0, h1 = zh[jm] - level, zh[j] - level
    dt = t[j] - t[jm]
    with np.errstate(divide='ignore', invalid='ignore'):
        v_in = (h0 - h1) / dt
        t0 = t[jm] + h0 / v_in
    t1 = t[j] + dt
    t_imp = np.where(t1 < t0, t1, t0)                    # min(t0, t1) as Python's min
    for r in np.flatnonzero(found).tolist():
        if not v_in[r] <= impact_speed:                 # (NaN as height_fits.impact_time)
            out[r] = float(t_imp[r]), 0.9
            continue
        k, d = int(j[r]), float(dt[r])
        sel = np.arange(max(k - 3, int(w0[r])), min(k + int(0.2 / d), int(w1[r]) - 1))
        c = crossings(t[sel], vz[sel], 0.0, True)
        out[r] = (float(t[k]), 0.4) if not len(c) else (float(c[0]), 0.9)
    return base, out
