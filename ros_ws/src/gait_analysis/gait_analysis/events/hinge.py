"""The heel-rise onset fit: level + creep (a line), then a quadratic rise after t0,
``a + b t + c max(t - t0, 0)**2`` with c > 0, least squares over t0 on a grid of
``ONSET_STEPS`` per frame. ROS-free; times [s], heights [m].

Many stances are fitted in one set of array operations (:func:`hinge_onsets`); one stance
(the live detector) is a batch of one. Every reduction is a running sum along a stance's
own samples and every other operation is element by element, so a stance's answer does not
depend on the stances beside it in the batch: live and offline get the same bits.

For each candidate t0, with the line projected out (orthonormal basis e0, e1 of constant
and centred time, zr the heights' remainder), q_i = (x_i - c)^2 after the onset and 0
before it; its sums against 1, x, x^2, ... over the samples after c are suffix sums of the
samples' powers, so all candidates cost O(samples + candidates) per stance:
|qr|^2 = sum q^2 - (e0.q)^2 - (e1.q)^2, qr.zr = q.zr, residual = zr.zr - (q.zr)^2 / |qr|^2.
"""
from __future__ import annotations

import numpy as np

from .signals import row_medians

ONSET_STEPS = 10         # hinge times tried per frame


def _running(a: np.ndarray) -> np.ndarray:
    """Sums of each row's samples from each index to the row's end (a running sum from the
    end: zeros padded after a row add nothing), with a zero column appended."""
    r = np.cumsum(a[..., ::-1], axis=-1)[..., ::-1]
    return np.concatenate([r, np.zeros(r.shape[:-1] + (1,))], axis=-1)


CHUNK = 64               # segments per set of array operations (arrays that stay in cache)


def hinge_onsets(segments) -> list[tuple[float, float] | None]:
    """(t0, rms residual [m]) of the best hinge fit to each segment (t, z), or None for a
    segment with fewer than five finite samples or no rising fit."""
    out: list[tuple[float, float] | None] = [None] * len(segments)
    rows = []
    for i, (t, z) in enumerate(segments):
        t, z = np.asarray(t, float), np.asarray(z, float)
        ok = np.isfinite(z)
        if not ok.all():
            t, z = t[ok], z[ok]
        if len(t) >= 5:
            rows.append((i, t, z))
    for k in range(0, len(rows), CHUNK):
        _fit_rows(rows[k:k + CHUNK], out)
    return out


def _fit_rows(rows: list, out: list) -> None:
    """Fit the segments ``rows`` [(index, t, z)] into ``out[index]``."""
    n = np.array([len(t) for _, t, _ in rows])
    big_n = int(n.max())
    mask = np.arange(big_n)[None, :] < n[:, None]
    tt = np.zeros((len(rows), big_n))
    zz = np.zeros((len(rows), big_n))
    for r, (_, t, z) in enumerate(rows):
        tt[r, :len(t)], zz[r, :len(t)] = t, z
    sel = np.arange(len(rows))
    # the candidates: np.arange(t[1], t[-2] + 1e-12, dt / ONSET_STEPS) of each row
    d = np.where(mask[:, 1:], np.diff(tt, axis=1), np.inf)
    step = row_medians(d, n - 1) / ONSET_STEPS
    start, stop = tt[:, 1], tt[sel, n - 2] + 1e-12
    count = np.ceil((stop - start) / step).astype(int)
    delta = (start + step) - start
    big_c = int(count.max())
    ci = np.arange(big_c)
    cand_ok = ci[None, :] < count[:, None]
    cands = start[:, None] + ci[None, :] * delta[:, None]
    # centred time, the line's basis and the heights' remainder (sums along each row)
    u = (tt - tt[:, :1]) * mask
    mean = np.cumsum(u, axis=1)[:, -1] / n
    x = (u - mean[:, None]) * mask
    xx = np.cumsum(x * x, axis=1)[:, -1]
    e0 = 1.0 / np.sqrt(n)
    e1 = x / np.sqrt(xx)[:, None]
    zsum = np.cumsum(zz, axis=1)[:, -1]
    e1z = np.cumsum(e1 * zz, axis=1)[:, -1]
    zr = (zz - (e0 * zsum * e0)[:, None] - e1z[:, None] * e1) * mask
    zrzr = np.cumsum(zr * zr, axis=1)[:, -1]
    one = mask.astype(float)
    x2 = x * x
    sums = _running(np.stack([one, x, x2, x2 * x, x2 * x2, e1, e1 * x, e1 * x2,
                              zr, zr * x, zr * x2]))
    c = cands - tt[:, :1] - mean[:, None]                  # candidates in centred time
    # index of each candidate's first sample after it (where its suffix starts)
    first = np.empty(c.shape, int)
    for r in range(len(rows)):
        first[r] = np.searchsorted(x[r, :n[r]], c[r], 'right')
    flat = (np.arange(len(rows)) * (big_n + 1))[:, None] + first
    g = sums.reshape(len(sums), -1)[:, flat]
    s0, s1, s2, s3, s4, f0, f1, f2, g0, g1, g2 = g
    c2 = c * c
    q4 = s4 - 4 * c * s3 + 6 * c2 * s2 - 4 * c2 * c * s1 + c2 * c2 * s0
    a0 = e0[:, None] * (s2 - 2 * c * s1 + c2 * s0)
    a1 = f2 - 2 * c * f1 + c2 * f0
    qq = q4 - a0 * a0 - a1 * a1
    qz = g2 - 2 * c * g1 + c2 * g0
    top = np.where(cand_ok, qq, 0.0).max(axis=1)
    good = cand_ok & (qq > 1e-12 * top[:, None]) & (qz > 0)
    ss = np.where(good, zrzr[:, None] - qz * qz / np.where(good, qq, 1.0), np.inf)
    best = np.argmin(ss, axis=1)
    for r, (i, _, _) in enumerate(rows):
        k = int(best[r])
        if good[r, k]:
            out[i] = (float(cands[r, k]), float(np.sqrt(max(ss[r, k], 0.0) / n[r])))


def hinge_onset(t: np.ndarray, z: np.ndarray) -> tuple[float, float] | None:
    """:func:`hinge_onsets` of one segment."""
    return hinge_onsets([(t, z)])[0]
