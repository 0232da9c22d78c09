"""The effort of the muscles' drive under first-order activation dynamics.

A torque u [N m] made through activation dynamics of time constant tau [s] needs the drive
e = u + tau du/dt. Over a periodic step with u continuous, the cross term 2 tau u du/dt
integrates to zero, so the drive's effort is the integral of u^2 plus tau^2 times the integral
of (du/dt)^2. The torque is quadratic over each Hermite-Simpson interval (points a, m, b), so
the rate term is exact: h / 3 (ra^2 + ra rb + rb^2) with the end rates
ra = (-3a + 4m - b) / h and rb = (a - 4m + 3b) / h.
"""
from __future__ import annotations

import casadi as ca
import numpy as np


def rate_effort(u, h):
    """Integral of sum_rows (du/dt)^2 over a domain whose torques ``u`` (casadi, rows x
    2K + 1 points) are quadratic over K intervals of length ``h`` [s]."""
    a, m, b = u[:, 0:-1:2], u[:, 1::2], u[:, 2::2]
    ra, rb = (-3 * a + 4 * m - b) / h, (a - 4 * m + 3 * b) / h
    return h / 3 * ca.sum2(ca.sum1(ra ** 2 + ra * rb + rb ** 2))


def continuity_rows(first_u, last_u, relabel_u: np.ndarray, charged: list[int]) -> list:
    """Expressions that vanish when the charged torques are continuous from each domain's
    last point to the next domain's first, and across the step's wrap (the next step's
    first point is this step's last with the legs swapped, ``relabel_u``)."""
    rows = [first_u[d + 1][charged] - last_u[d][charged] for d in range(len(first_u) - 1)]
    rows.append(first_u[0][charged] - (ca.DM(relabel_u) @ last_u[-1])[charged])
    return rows
