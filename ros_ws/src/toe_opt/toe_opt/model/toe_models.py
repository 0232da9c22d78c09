"""How the toe (metatarsophalangeal) joint makes its torque, inside the step NLP.

Three models (``SolveOptions.toe``), 9-link walker only:

- ``actuated`` (the paper): the toe torque is free and charged in the effort cost like every
  other joint; a stiffness is identified afterwards as ``k = -tau / theta``.
- ``passive``: a linear spring, ``tau = -k (theta - theta0)`` with ``theta0 = 0`` (the toe is
  straight when unloaded, as in the tested carbon-fibre springs), one ``k >= 0`` for both feet.
  The spring torque is not charged in the cost (a spring needs no effort). With
  ``SolveOptions.toe_damping_nm_s_per_rad`` b > 0 the joint is a spring and a damper in
  parallel, ``tau = -k theta - b theta'`` (neither charged: what the damper takes out, the
  charged joints must put in).
- ``per-domain``: a variable-stiffness device, one ``k_n >= 0`` per gait domain acting on both
  toes while the walker is in domain n (by the leg-swap symmetry of the step, a device on one
  foot passes through every domain once as trailing and once as leading foot). The device
  changes stiffness without adding energy: at every domain change (and at the step's end,
  into the next step's first domain) ``(k_next - k_now) theta^2 <= 0`` for each toe. Raising
  k on a deflected spring would create stored energy from nothing; unconstrained, the optimum
  let the toe bend freely to its stop and then switched a stiff spring on (about 20 J per
  gait cycle for free).

- ``locked`` (k = infinity inside the same walker, with ``SolveOptions.toe_stiffness_lock``):
  the toe joints are held at 0; their torque is whatever holding them takes, a constraint
  torque, not charged. The held contacts drop the MTP row of a flat foot (see
  ``gait_domains.locked_toe``): with the toe locked, heel, MTP and toe tip are collinear on
  one rigid body, and the third contact would repeat the other two.

For the spring models the stiffness bounds are NLP *parameters* ``[k_lo, k_hi]`` [N m/rad], so
``k_lo = k_hi`` gives J(k) at a fixed spring and ``[0, k_max]`` the free optimum without a
new solver. The spring curve (``tuning.spring_curve``) still solves k = infinity with the 7-link walker
(the paper's rigid foot, same foot mass and length); the model study uses ``locked``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

TOE_MODELS = ('actuated', 'passive', 'per-domain', 'locked')
K_MAX_NM_PER_RAD = 20.0 * 180.0 / math.pi      # upper bound of a free spring: 20 Nm/deg


def toe_locked(options: dict) -> bool:
    """Whether SolveOptions (as a dict: ``asdict`` or a solution file's ``options``) hold
    the toe joints at 0: the ``locked`` toe model or ``toe_stiffness_lock``."""
    return bool(options.get('toe_stiffness_lock', False)) or options.get('toe') == 'locked'


@dataclass(frozen=True)
class SpringSetting:
    """Parameter values of the spring models: the stiffness range [N m/rad]."""

    k_lo: float = 0.0
    k_hi: float = K_MAX_NM_PER_RAD

    @classmethod
    def at(cls, k_nm_per_rad: float | None) -> 'SpringSetting':
        """None: k free in [0, K_MAX]; a number: k fixed there."""
        if k_nm_per_rad is None:
            return cls()
        k = float(k_nm_per_rad)
        if not (math.isfinite(k) and k >= 0):
            raise ValueError(f'toe stiffness must be finite and >= 0 (the locked toe is the '
                             f'7-link walker), got {k_nm_per_rad!r}')
        return cls(k, k)

    @property
    def fixed(self) -> bool:
        return self.k_lo == self.k_hi


def toe_rows(coord_names) -> dict[str, int]:
    """Side ('r' / 'l') -> index of its toe joint in the actuated torque vector (the
    coordinates from index 3)."""
    return {n[0]: i - 3 for i, n in enumerate(coord_names) if n.endswith('_mtp')}


class ToeJoint:
    """The toe model's variables and constraints in one :class:`casadi.Opti` problem.

    ``P``: the toe parameters ``[k_lo, k_hi]`` [N m/rad]; ``mg``: body weight [N]
    (symbolic), the torque scale is ``0.1 m g``.
    """

    N_PARAMS = 2

    def __init__(self, kind: str, coord_names, n_domains: int, opti: ca.Opti, P, mg):
        if kind not in TOE_MODELS:
            raise ValueError(f'unknown toe model {kind!r}; expected one of {TOE_MODELS}')
        self.kind = kind
        self.rows = toe_rows(coord_names)
        if kind != 'actuated' and not self.rows:
            raise ValueError(f'toe model {kind!r} needs the 9-link walker (toe joints)')
        self.P, self.scale = P, 0.1 * mg
        self.k_s = None
        if kind in ('passive', 'per-domain'):
            self.k_s = opti.variable(1 if kind == 'passive' else n_domains)
            opti.subject_to(opti.bounded(P[0] / self.scale, self.k_s, P[1] / self.scale))

    @property
    def spring(self) -> bool:
        return self.k_s is not None

    def charged(self, nu: int) -> list[int]:
        """Torque rows in the effort cost: all for the actuated toe, none of the toes else
        (a spring needs no effort; the locked toe's torque is a constraint torque)."""
        return [r for r in range(nu) if not (self.kind != 'actuated'
                                             and r in self.rows.values())]

    def constrain(self, opti: ca.Opti, d: int, u_s, q, dq=None, damping: float = 0.0) -> None:
        """The spring law in domain ``d`` (u_s in units of 0.1 m g): ``tau = -k theta``, and
        ``- b theta'`` with a ``damping`` b > 0 [N m s/rad] (needs ``dq``)."""
        if not (math.isfinite(damping) and damping >= 0):
            raise ValueError(f'toe damping must be finite and >= 0 N m s/rad, got {damping!r}')
        if not self.spring:
            return
        k_s = self.k_s[0 if self.kind == 'passive' else d]
        for r in self.rows.values():
            law = u_s[r, :] + k_s * q[r + 3, :]
            if damping > 0:             # no rate term at all without a damper
                law = law + (damping / self.scale) * dq[r + 3, :]
            opti.subject_to(law == 0)

    def no_energy_injection(self, opti: ca.Opti, q_ends, R) -> None:
        """Per-domain device: stiffness may only rise where the toe is straight.
        ``q_ends``: q at the end of each domain (list); ``R``: the leg-swap relabelling."""
        if self.kind != 'per-domain':
            return
        n = len(q_ends)
        for d in range(n):
            q = q_ends[d] if d < n - 1 else R @ q_ends[d]     # last: into the next step
            dk = self.k_s[(d + 1) % n] - self.k_s[d]
            for r in self.rows.values():
                opti.subject_to(dk * q[r + 3] ** 2 <= 0)

    def stiffness(self):
        """Symbolic k [N m/rad] (empty for the actuated toe)."""
        return self.scale * self.k_s if self.spring else ca.MX(0, 1)

    @staticmethod
    def parameter_values(setting: SpringSetting) -> np.ndarray:
        return np.array([setting.k_lo, setting.k_hi], float)
