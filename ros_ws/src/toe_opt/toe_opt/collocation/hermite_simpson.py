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
