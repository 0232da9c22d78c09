"""When a marker leaves or reaches its contact level: touch-down and lift-off fits on a
marker's height [m] over that level, times [s] in the recording's clock. ROS-free; shared
by the offline and the live detectors and by :mod:`.stance_phases`.

The part of an approach or a lift between a low and a high level is fitted by a quadratic
and extrapolated to zero height: sub-frame, and not delayed by the thresholds."""
from __future__ import annotations

import numpy as np

from .signals import crossings, run_start


def quad_root(tt: np.ndarray, hh: np.ndarray, t_ref: float) -> float | None:
    """Time where a least-squares quadratic of height h(t) reaches 0, nearest ``t_ref`` (its
    vertex if it never does); None with fewer than three distinct samples. (A handful of
    samples: plain floats are faster here than numpy calls.)"""
    if len(tt) < 3:
        return None
    x = [v - t_ref for v in tt.tolist()]
    scale = max(max(abs(v) for v in x), 1e-9)                 # well-conditioned in u
    # the sums of the normal equations, each added up in sample order
    s1 = s2 = s3 = s4 = r2 = r1 = r0 = 0.0
    for v, hv in zip(x, hh.tolist()):
        u = v / scale
        u2 = u * u
        s1 += u
        s2 += u2
        s3 += u2 * u
        s4 += u2 * u2
        r2 += u2 * hv
        r1 += u * hv
        r0 += hv
    s0 = float(len(x))
    # normal equations [s4 s3 s2; s3 s2 s1; s2 s1 s0] [a b c]' = [r2 r1 r0]' (Cramer)
    det = s4 * (s2 * s0 - s1 * s1) - s3 * (s3 * s0 - s1 * s2) + s2 * (s3 * s1 - s2 * s2)
    if abs(det) < 1e-12 * s0 ** 3:
        return None
    a = (r2 * (s2 * s0 - s1 * s1) - s3 * (r1 * s0 - s1 * r0) + s2 * (r1 * s1 - s2 * r0)) / det
    b = (s4 * (r1 * s0 - s1 * r0) - r2 * (s3 * s0 - s1 * s2) + s2 * (s3 * r0 - r1 * s2)) / det
    c = (s4 * (s2 * r0 - r1 * s1) - s3 * (s3 * r0 - r1 * s2) + r2 * (s3 * s1 - s2 * s2)) / det
    if abs(a) < 1e-12 * max(abs(b), abs(c), 1e-300):
        return t_ref - scale * c / b if b else None
    disc = b * b - 4 * a * c
    if disc < 0:
        return t_ref - scale * b / (2 * a)
    sq = disc ** 0.5
    roots = ((-b + sq) / (2 * a), (-b - sq) / (2 * a))
    return t_ref + scale * min(roots, key=abs)


def transition(t, h, start: int, stop: int, low: float, high: float, rising: bool):
    """Lift-off (rising) or touch-down time of a marker whose height over its contact level
    is ``h``, searched in samples [start, stop). The segment between ``low`` and ``high``
    next to the contact is fitted by a quadratic and extrapolated to zero height: exact
    for a soft (quadratic) and for an impact (linear) approach, and not delayed by the
    threshold. Returns (time, confidence) or None."""
    a0, b0 = max(start, 0), min(stop, len(h))
    if b0 - a0 < 2:
        return None
    hs = h[a0:b0]
    if rising:
        m = hs > high
        j = int(np.argmax(m))
        if not m[j]:
            # the window ends before the rise passes `high` over this level (a live stream
            # decides at the frame the rise passes it over the running minimum, which lies
            # lower by the noise): the band ends at the last sample, if it is above `low`
            j = len(hs) - 1
            if not hs[j] > low:
                return None
        lo = run_start(hs > low, j)
        if lo == 0 and hs[0] > low:
            return None                      # never near the ground in the window
        s0, s1 = a0 + lo, a0 + j + 1
        t_ref = t[s0 - 1] if lo > 0 else t[s0]
    else:
        m = hs <= low
        j = int(np.argmax(m))
        if not m[j] or j == 0:
            return None
        s0, s1 = a0 + run_start(hs <= high, j), a0 + j
        t_ref = t[a0 + j]
    if rising and s1 - s0 < 3:
        # a fast lift crosses the band in fewer than three frames: the fit also takes the
        # last samples at the contact level, where the rise starts
        s0 = max(a0, s1 - 3)
    tt, hh = t[s0:s1], h[s0:s1]
    t0 = quad_root(tt, hh, t_ref)
    if t0 is None:
        # too few samples between the levels: interpolate the low crossing (rising: from
        # the last sample at or below `low` before the band, or the first searched one)
        if rising:
            below = np.flatnonzero(h[a0:s1 - 1] <= low)
            k = a0 + int(below[-1]) if len(below) else max(s0 - 1, 0)
        else:
            k = a0 + j - 1
        h0, h1 = h[k], h[k + 1]
        t0 = t[k] + (low - h0) / (h1 - h0) * (t[k + 1] - t[k]) if h1 != h0 else t[k]
        return (float(t0), 0.5) if np.isfinite(t0) else None     # a missing sample there
    conf = 1.0 if len(tt) >= 4 else 0.8
    dt = t[1] - t[0]
    # a root far outside the fitted segment means the fit is not to be trusted; a lift may
    # go back to the frame before the first searched sample (where the rise starts: at a
    # high frame rate that is more than three frames before a fast rise's band)
    first = min(tt[0], t[a0] - dt) if rising else tt[0]
    if not (first - 3 * dt <= t0 <= tt[-1] + 3 * dt):
        return None
    return float(t0), conf


def impact_time(t0: float, t1: float, h0: float, h1: float, impact_speed: float):
    """Touch-down of a heel coming down from height ``h0`` (time ``t0``) to ``h1`` (``t1``)
    faster than ``impact_speed``: its constant-velocity approach extrapolated to zero height
    (at most a frame after ``t1``). None for a slower approach."""
    dt = t1 - t0
    v_in = (h0 - h1) / dt
    if v_in <= impact_speed:
        return None
    return float(min(t0 + h0 / v_in, t1 + dt))


def touch_down(t, h, start: int, stop: int, low: float, impact_speed: float, vz):
    """Heel-strike time from the heel height ``h`` over its contact level.

    Impact (the heel enters the last ``low`` metres faster than ``impact_speed``): the
    constant-velocity approach is extrapolated to zero height. Soft landing: the heel
    vertical velocity ``vz`` crosses zero (the heel stops descending). Returns (time,
    confidence) or None."""
    idx = np.arange(max(start, 1), min(stop, len(h)))
    below = idx[h[idx] <= low]
    if not len(below):
        return None
    j = below[0]
    dt = t[j] - t[j - 1]
    t0 = impact_time(t[j - 1], t[j], h[j - 1], h[j], impact_speed)
    if t0 is not None:
        return t0, 0.9
    sel = np.arange(max(j - 3, 0), min(j + int(0.2 / dt), len(h) - 1))
    c = crossings(t[sel], vz[sel], 0.0, True)
    if not len(c):
        return float(t[j]), 0.4
    return float(c[0]), 0.9


def lift_off(t, z, i0: int, i1: int, low: float, high: float, rise_speed: float = 0.0):
    """Time a marker leaves its contact level, searched in samples [i0, i1).

    The lift is the first rise of more than ``high`` above the running minimum; its contact
    level is the height where that monotonic rise starts (for a toe marker that dips as the
    foot rolls over the toes, the bottom of the dip)."""
    if i1 - i0 < 3:
        return None
    seg = z[i0:i1]
    m = seg - np.fmin.accumulate(seg) > high           # above the running minimum (NaN-safe)
    j = int(np.argmax(m))
    if not m[j]:
        return None
    dt = (t[i1 - 1] - t[i0]) / (i1 - 1 - i0) if rise_speed else 0.0
    # back to where the rise starts (a step slower than rise_speed)
    slow = np.flatnonzero(~(seg[1:j + 1] - seg[:j] > rise_speed * dt))
    k = int(slow[-1]) + 1 if len(slow) else 0
    level = seg[k]
    # searched to i1, not to j: the rise is measured from the running minimum, the fit from
    # the level where the rise starts (higher by the noise): it may pass `high` a frame later
    return transition(t, z - level, i0 + k, i1, low, high, rising=True)


def heel_strike_level(zh_near: np.ndarray, stance_level: float, low: float) -> float:
    """Level [m] a heel touches down onto: its stance level, or its lowest height around
    the strike ``zh_near`` if that is more than ``low`` below it. (Offline and live.)"""
    lowest = float(np.nanmin(zh_near)) if len(zh_near) else stance_level
    return lowest if stance_level - lowest > low else stance_level
