"""Sampled-signal helpers of the event detectors: low-pass filtering, level crossings,
sub-sample extrema, percentiles and noise. ROS-free; samples along axis 0."""
from __future__ import annotations

import numpy as np
from scipy.signal import butter, filtfilt, lfilter


def lowpass(x: np.ndarray, fs: float, fc: float, causal: bool = False) -> np.ndarray:
    """4th-order Butterworth low-pass along axis 0; NaN gaps bridged linearly first."""
    x = np.asarray(x, float)
    if fc is None or fc >= 0.5 * fs:
        return x.copy()
    b, a = butter(4, fc / (0.5 * fs))
    y = x.copy()
    flat = y.reshape(len(y), -1)
    t = np.arange(len(y))
    for j in range(flat.shape[1]):
        col = flat[:, j]
        ok = np.isfinite(col)
        if ok.sum() < 2:
            continue
        col[~ok] = np.interp(t[~ok], t[ok], col[ok])
        if causal:
            flat[:, j] = lfilter(b, a, col - col[0]) + col[0]
        elif len(col) > 3 * max(len(a), len(b)):
            flat[:, j] = filtfilt(b, a, col)
    return y


def crossings(t, x, level, rising: bool) -> np.ndarray:
    """Interpolated times where x crosses ``level`` upward (rising) or downward."""
    above = x > level
    idx = np.flatnonzero(above[1:] != above[:-1])
    idx = idx[above[idx + 1]] if rising else idx[~above[idx + 1]]
    x0, x1 = x[idx], x[idx + 1]
    frac = (level - x0) / (x1 - x0)
    return t[idx] + frac * (t[idx + 1] - t[idx])


def refine_peak(t, y, i) -> float:
    """Sub-sample time of an extremum at sample i (parabola through i-1, i, i+1)."""
    if i <= 0 or i >= len(y) - 1:
        return float(t[i])
    y0, y1, y2 = float(y[i - 1]), float(y[i]), float(y[i + 1])
    den = y0 - 2 * y1 + y2
    if den == 0 or not np.isfinite(den):
        return float(t[i])
    off = 0.5 * (y0 - y2) / den
    return float(t[i] + min(max(off, -1.0), 1.0) * (t[i + 1] - t[i]))


def percentile(x: np.ndarray, q: float) -> float:
    """``np.nanpercentile(x, q)`` (linear) of a 1-D array, without its per-call overhead."""
    x = x[np.isfinite(x)]
    if not len(x):
        return float('nan')
    pos = q / 100.0 * (len(x) - 1)
    k = int(pos)
    if k + 1 >= len(x):
        return float(np.max(x))
    p = np.partition(x, (k, k + 1))
    return float(p[k] + (pos - k) * (p[k + 1] - p[k]))


def median(x) -> float:
    """``np.median`` of a 1-D array (NaN if any value is NaN), without its per-call overhead:
    the same value to the bit (the mean of the two middle values for an even length)."""
    x = np.asarray(x, float).ravel()
    n = len(x)
    if not n or np.isnan(x).any():
        return float('nan')
    k = n // 2
    if n % 2:
        return float(np.partition(x, k)[k])
    p = np.partition(x, (k - 1, k))
    return float((p[k - 1] + p[k]) / 2)


def window_medians(x: np.ndarray, starts: np.ndarray, width: int) -> np.ndarray:
    """:func:`median` of each window ``x[s:s + width]`` for s in ``starts``, in one call
    (the same values to the bit)."""
    w = np.asarray(x, float)[np.asarray(starts)[:, None] + np.arange(width)]
    k = width // 2
    if width % 2:
        out = np.partition(w, k, axis=1)[:, k]
    else:
        p = np.partition(w, (k - 1, k), axis=1)
        out = (p[:, k - 1] + p[:, k]) / 2
    if np.isnan(w).any():
        out[np.isnan(w).any(axis=1)] = np.nan
    return out


def padded_rows(x: np.ndarray, starts, widths, fill: float = np.nan):
    """(rows, col): row r holds ``x[starts[r] + i]`` for i < widths[r] and ``fill`` after
    (many windows of one signal as one array); ``col`` is ``arange`` of the widest."""
    starts, widths = np.asarray(starts, int), np.asarray(widths, int)
    col = np.arange(int(widths.max()) if len(widths) else 0)
    idx = np.minimum(starts[:, None] + col[None, :], len(x) - 1)
    return np.where(col[None, :] < widths[:, None], x[idx], fill), col


def run_start(mask: np.ndarray, j: int) -> int:
    """Smallest i <= j with mask[i:j] all true (the start of the run ending before j)."""
    false = np.flatnonzero(~mask[:j])
    return int(false[-1]) + 1 if len(false) else 0


def row_medians(d: np.ndarray, m: np.ndarray) -> np.ndarray:
    """:func:`median` of the first m[r] values of each row of d (the rest +inf), m >= 1."""
    d = np.sort(d, axis=1)
    rows = np.arange(len(d))
    k = m // 2
    hi = d[rows, k]
    return np.where(m % 2 == 1, hi, (d[rows, np.maximum(k - 1, 0)] + hi) / 2)


def noise_sigmas(z: np.ndarray, runs: list[tuple[int, int]]) -> list[float]:
    """:func:`noise_sigma` of each run ``z[a:b]``, the runs without a missing sample in one
    set of array operations (the same values to the bit)."""
    out = [float('nan')] * len(runs)
    whole = [i for i, (a, b) in enumerate(runs) if b - a >= 7]
    missing = ~np.isfinite(z)
    if missing.any():
        holed = {i for i in whole if missing[runs[i][0]:runs[i][1]].any()}
        for i in holed:
            out[i] = noise_sigma(z[runs[i][0]:runs[i][1]])
        whole = [i for i in whole if i not in holed]
    if not whole:
        return out
    n = np.array([runs[i][1] - runs[i][0] - 2 for i in whole])      # second differences
    d2 = np.full((len(whole), int(n.max())), np.inf)
    for r, i in enumerate(whole):
        a, b = runs[i]
        d2[r, :n[r]] = np.diff(z[a:b], 2)
    med = row_medians(d2, n)
    mad = row_medians(np.abs(d2 - med[:, None]), n)
    for r, i in enumerate(whole):
        out[i] = float(1.4826 * mad[r] / np.sqrt(6.0))
    return out


def noise_sigma(z: np.ndarray) -> float:
    """Robust sigma of white noise on a smooth signal: MAD of the second difference
    (var(d2) = 6 sigma^2 for white noise), NaN-safe."""
    d2 = np.diff(z[np.isfinite(z)], 2)
    if len(d2) < 5:
        return float('nan')
    return float(1.4826 * median(np.abs(d2 - median(d2))) / np.sqrt(6.0))
