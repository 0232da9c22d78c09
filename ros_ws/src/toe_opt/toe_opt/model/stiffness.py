"""Toe-joint stiffness from an optimal toe angle and torque (paper, "Computation of toe joint
stiffness").

Sign: the toe angle theta is positive in dorsiflexion and the joint torque tau is the torque
the joint applies to the toe segment, positive in the same sense. A passive spring at rest at
theta = 0 applies tau = -k theta, so the stiffness is ``k = -tau / theta`` [N m/rad]; k > 0
means the joint resists the deflection like a spring.

- time-varying profile: ``k(t) = -tau(t) / theta(t)``, NaN wherever |theta| is below
  ``angle_threshold_rad`` (the ratio is undefined there; it is never reported as a number);
- per domain: least-squares slope of -tau on theta through the origin, quadrature-weighted,
  ``k = -sum w tau theta / sum w theta^2``; undefined (NaN) if the domain never deflects
  the toe beyond the threshold.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

DEG = math.pi / 180.0


def nm_per_rad_to_nm_per_deg(k: float) -> float:
    return k * DEG


@dataclass(frozen=True)
class DomainStiffness:
    name: str
    stiffness_nm_per_rad: float     # NaN if undefined
    max_abs_angle_rad: float
    defined: bool

    @property
    def stiffness_nm_per_deg(self) -> float:
        return nm_per_rad_to_nm_per_deg(self.stiffness_nm_per_rad)


def profile(theta: np.ndarray, tau: np.ndarray, angle_threshold_rad: float = 0.5 * DEG):
    """k(t) = -tau/theta [N m/rad]; NaN where |theta| < threshold."""
    theta = np.asarray(theta, float)
    tau = np.asarray(tau, float)
    k = np.full(theta.shape, np.nan)
    ok = np.abs(theta) >= angle_threshold_rad
    k[ok] = -tau[ok] / theta[ok]
    return k


def domain_stiffness(name: str, theta: np.ndarray, tau: np.ndarray, weights=None,
                     angle_threshold_rad: float = 0.5 * DEG) -> DomainStiffness:
    """Least-squares stiffness through the origin for one domain."""
    theta = np.asarray(theta, float)
    tau = np.asarray(tau, float)
    w = np.ones_like(theta) if weights is None else np.asarray(weights, float)
    peak = float(np.max(np.abs(theta))) if len(theta) else 0.0
    if peak < angle_threshold_rad:
        return DomainStiffness(name, math.nan, peak, False)
    k = -float(np.sum(w * tau * theta) / np.sum(w * theta ** 2))
    return DomainStiffness(name, k, peak, True)
