"""Hermite-Simpson collocation (separated form) and Simpson quadrature weights (paper Eqs. 4-5).

A domain with ``K`` intervals has ``M = 2K + 1`` points: even indices are knots, odd indices
are interval midpoints. With interval length ``dt`` (knot to knot), for the state
``x = [q, q']`` with derivative ``f = [q', q'']``::

    x_mid - (x_a + x_b)/2 - dt/8 (f_a - f_b) = 0
    x_b - x_a - dt/6 (f_a + 4 f_mid + f_b) = 0
"""
from __future__ import annotations

import numpy as np


def defects(x_a, x_mid, x_b, f_a, f_mid, f_b, dt):
    """The two Hermite-Simpson defect vectors of one interval (CasADi or numpy)."""
    interp = x_mid - 0.5 * (x_a + x_b) - dt / 8.0 * (f_a - f_b)
    simpson = x_b - x_a - dt / 6.0 * (f_a + 4.0 * f_mid + f_b)
    return interp, simpson


def interpolate(x_a, f_a, f_mid, f_b, dt, s):
    """The state between the points as Hermite-Simpson assumes it: x(t), t = s dt, with x'
    quadratic through f_a, f_mid, f_b (CasADi or numpy; s a scalar in [0, 1])."""
    t = s * dt
    return (x_a + f_a * t + (-3.0 * f_a + 4.0 * f_mid - f_b) * (t * t / (2.0 * dt))
            + (2.0 * f_a - 4.0 * f_mid + 2.0 * f_b) * (t ** 3 / (3.0 * dt * dt)))


def quadratic(y_a, y_mid, y_b, s):
    """The Lagrange quadratic through (0, y_a), (1/2, y_mid), (1, y_b) at s in [0, 1]: how
    the transcription's controls and contact forces vary between the points (CasADi or
    numpy; s a scalar)."""
    return (2 * (s - 0.5) * (s - 1) * y_a - 4 * s * (s - 1) * y_mid
            + 2 * s * (s - 0.5) * y_b)


def simpson_weights(n_points: int) -> np.ndarray:
    """Weights w_j (per unit interval length dt) for ``n_points = 2K + 1`` points.

    ``sum_j dt * w_j g_j`` integrates g over the domain: 1/6 at the ends, 2/3 at midpoints
    and 1/3 at interior knots.
    """
    if n_points < 3 or n_points % 2 == 0:
        raise ValueError(f'need an odd number of points >= 3, got {n_points}')
    w = np.full(n_points, 1.0 / 3.0)
    w[1::2] = 2.0 / 3.0
    w[0] = w[-1] = 1.0 / 6.0
    return w


def resample(q, dq, ddq, controls, n_points: int, duration: float):
    """One domain's points (columns; ``2K + 1`` of them) moved onto ``n_points`` points over
    the same ``duration`` [s] along the Hermite-Simpson interpolant itself: q and q' as
    :func:`interpolate` gives them from q' and q'', q'' and each array of ``controls``
    (torques, contact forces) by :func:`quadratic`. A solution resampled this way nearly
    satisfies the defects of the new mesh (a linear interpolation of the points does not:
    on a mesh twice as fine it broke a thousand defect rows by up to 1.3). Returns
    (q, dq, ddq, [controls]) on the new points."""
    q, dq, ddq = (np.asarray(a, float) for a in (q, dq, ddq))
    k_old = (q.shape[1] - 1) // 2
    dt = duration / k_old
    s = np.linspace(0.0, 1.0, n_points) * k_old
    i = np.minimum(np.floor(s).astype(int), k_old - 1)        # old interval of each point
    sig = s - i                                                # position in it, [0, 1]
    a, m, b = 2 * i, 2 * i + 1, 2 * i + 2

    def along(x, f):
        return interpolate(x[:, a], f[:, a], f[:, m], f[:, b], dt, sig)

    def quad(y):
        y = np.asarray(y, float)
        return quadratic(y[:, a], y[:, m], y[:, b], sig)
    return along(q, dq), along(dq, ddq), quad(ddq), [quad(c) for c in controls]
