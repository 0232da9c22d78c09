"""The integrands of the objective at the collocation points (Simpson-weighted by the caller).

- effort, squared: sum u^2 [N^2 m^2] (the paper's Eq. 5-6);
- effort, absolute: sum |u| [N m], smoothed at ABS_SMOOTHING_NM (muscle's metabolic rate
  while it holds a force grows about in proportion to the force);
- muscle work: the positive joint power, plus the negative at a ratio, in units of
  0.1 m g rad/s, smoothed at WORK_SMOOTHING.
"""
from __future__ import annotations

import casadi as ca

EFFORT_NORMS = ('squared', 'absolute')
ABS_SMOOTHING_NM = 1.0      # |u| ~ sqrt(u^2 + s^2) - s: smooth at zero torque [N m]
WORK_SMOOTHING = 1e-3       # [0.1 m g rad/s]: smooths max(0, power) at zero power


def effort_integrand(u, norm: str = 'squared'):
    """Per point (columns) sum over rows of u^2 or |u| (``u`` in N m)."""
    if norm == 'squared':
        return ca.sum1(u ** 2)
    if norm == 'absolute':
        return ca.sum1(ca.sqrt(u ** 2 + ABS_SMOOTHING_NM ** 2) - ABS_SMOOTHING_NM)
    raise ValueError(f'effort norm {norm!r}: one of {", ".join(EFFORT_NORMS)}')


def work_integrand(power, negative_ratio: float):
    """Per point the muscles' spent power: positive + ``negative_ratio`` x negative (``power``
    rows x points, in 0.1 m g rad/s)."""
    positive = 0.5 * (power + ca.sqrt(power ** 2 + WORK_SMOOTHING ** 2))
    return ca.sum1(positive + negative_ratio * (positive - power))
