"""Planar floating-base walkers (7-link rigid feet, 9-link with toe joints), symbolic in CasADi.

Frame and sign conventions (sagittal plane, REP-103 axes: x forward, z up):

- Generalised coordinates ``q = [x, z, pitch, r_hip, r_knee, r_ankle, (r_mtp),
  l_hip, l_knee, l_ankle, (l_mtp)]``: ``x, z`` the hip joint position [m], ``pitch`` the HAT
  angle [rad]; the rest are relative joint angles [rad].
- Every angle is positive counter-clockwise when the plane is drawn with x to the right and
  z up (a rotation about -y). Hence: pitch > 0 leans the trunk backward; hip > 0 is flexion
  (thigh forward); knee < 0 is flexion; ankle > 0 is dorsiflexion (toes up); mtp > 0 is toe
  dorsiflexion. In the URDF export every revolute axis is ``0 -1 0``, the same convention.
- With all angles zero the walker stands straight, feet flat, soles at ``z - leg_length``.

The equations of motion ``M(q) q'' + h(q, q') = B u + J(q)^T F`` come from the Lagrangian
(``T = sum 1/2 m v_c^2 + 1/2 I w^2``, ``V = sum m g z_c``), derived symbolically; ``h`` holds
Coriolis, centrifugal and gravity terms. Contact points per foot: ``heel``, ``mtp``, ``toe``
(the toe tip; for the 7-link model the front end of the rigid foot).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from .anthropometry import G, Anthropometry

SIDES = ('r', 'l')
CONTACT_POINTS = ('heel', 'mtp', 'toe')


def _rot(phi, v):
    """Rotate the planar vector ``v = (x, z)`` counter-clockwise by ``phi``."""
    c, s = ca.cos(phi), ca.sin(phi)
    return ca.vertcat(c * v[0] - s * v[1], s * v[0] + c * v[1])


@dataclass(frozen=True)
class Segment:
    name: str
    mass: float
    inertia: float          # about the COM, around the plane normal [kg m^2]


class Walker:
    """Symbolic model of one walker; numeric CasADi Functions are built on first use.

    ``subject``: optional CasADi SX symbol ``[height, mass]`` that ``params`` depends on (see
    :meth:`Anthropometry.symbolic`); every Function then takes it as its last input.
    """

    def __init__(self, params: Anthropometry, subject: ca.SX | None = None):
        self.p = params
        self._extra = [] if subject is None else [subject]
        self.has_toes = params.model == '9link'
        leg = ['hip', 'knee', 'ankle'] + (['mtp'] if self.has_toes else [])
        self.joint_names = [f'{s}_{j}' for s in SIDES for j in leg]
        self.coord_names = ['x', 'z', 'pitch'] + self.joint_names
        self.nq = len(self.coord_names)
        self.nu = len(self.joint_names)
        self._q = ca.SX.sym('q', self.nq)
        self._dq = ca.SX.sym('dq', self.nq)
        self._build()

    # ------------------------------------------------------------------ kinematics
    def index(self, name: str) -> int:
        return self.coord_names.index(name)

    def _leg(self, q, side):
        p = self.p
        i = self.index
        hip = q[0:2]
        phi_th = q[2] + q[i(f'{side}_hip')]
        phi_sh = phi_th + q[i(f'{side}_knee')]
        phi_f = phi_sh + q[i(f'{side}_ankle')]
        knee = hip + _rot(phi_th, (0, -p.thigh_length))
        ankle = knee + _rot(phi_sh, (0, -p.shank_length))
        heel = ankle + _rot(phi_f, (-p.ankle_from_heel, -p.foot_height))
        mtp = ankle + _rot(phi_f, (p.mtp_from_heel - p.ankle_from_heel, -p.foot_height))
        if self.has_toes:
            phi_toe = phi_f + q[i(f'{side}_mtp')]
            toe = mtp + _rot(phi_toe, (p.toe_length, 0))
            toe_com = mtp + _rot(phi_toe, (p.toe_com * p.toe_length, 0))
        else:
            phi_toe = phi_f
            toe = ankle + _rot(phi_f, (p.foot_length - p.ankle_from_heel, -p.foot_height))
            toe_com = None
        foot_com = ankle + _rot(phi_f, (p.foot_com_x * p.foot_length - p.ankle_from_heel,
                                        (p.foot_com_z - 1.0) * p.foot_height))
        return {
            'angles': {'thigh': phi_th, 'shank': phi_sh, 'foot': phi_f, 'toe': phi_toe},
            'points': {'hip': hip, 'knee': knee, 'ankle': ankle, 'heel': heel, 'mtp': mtp,
                       'toe': toe},
            'coms': {'thigh': hip + _rot(phi_th, (0, -p.thigh_com * p.thigh_length)),
                     'shank': knee + _rot(phi_sh, (0, -p.shank_com * p.shank_length)),
                     'foot': foot_com, 'toe': toe_com},
        }

    def _bodies(self, q):
        """(name, mass, inertia, com position, absolute angle) of every segment."""
        p = self.p
        out = [('hat', p.hat_mass, p.hat_mass * (p.hat_gyration * p.hat_length) ** 2,
                q[0:2] + _rot(q[2], (0, p.hat_com * p.hat_length)), q[2])]
        foot_len = p.foot_length
        for s in SIDES:
            leg = self._leg(q, s)
            a, c = leg['angles'], leg['coms']
            out.append((f'{s}_thigh', p.thigh_mass,
                        p.thigh_mass * (p.thigh_gyration * p.thigh_length) ** 2,
                        c['thigh'], a['thigh']))
            out.append((f'{s}_shank', p.shank_mass,
                        p.shank_mass * (p.shank_gyration * p.shank_length) ** 2,
                        c['shank'], a['shank']))
            out.append((f'{s}_foot', p.foot_mass, p.foot_mass * (p.foot_gyration * foot_len) ** 2,
                        c['foot'], a['foot']))
            if self.has_toes:
                out.append((f'{s}_toe', p.toe_mass,
                            p.toe_mass * (p.toe_gyration * p.toe_length) ** 2,
                            c['toe'], a['toe']))
        return out

    # ------------------------------------------------------------------ dynamics
    def _build(self):
        q, dq = self._q, self._dq
        M = ca.SX.zeros(self.nq, self.nq)
        V = 0
        com = ca.SX.zeros(2)
        mtot = 0
        for _, m, inertia, c, ang in self._bodies(q):
            Jc = ca.jacobian(c, q)
            Jw = ca.jacobian(ang, q)
            M += m * (Jc.T @ Jc) + inertia * (Jw.T @ Jw)
            V += m * G * c[1]
            com += m * c
            mtot += m
        M = 0.5 * (M + M.T)
        T = 0.5 * ca.dot(dq, M @ dq)
        h = ca.jacobian(M @ dq, q) @ dq - ca.gradient(T, q) + ca.gradient(V, q)
        self._M, self._h, self._T, self._V = M, h, T, V
        self._com = com / mtot
        self.B = np.vstack([np.zeros((3, self.nu)), np.eye(self.nu)])

    @cached_property
    def mass_matrix(self) -> ca.Function:
        """M(q) [kg, kg m, kg m^2]."""
        return ca.Function('M', [self._q] + self._extra, [self._M])

    @cached_property
    def bias(self) -> ca.Function:
        """h(q, dq) = C(q, dq) dq + G(q) [N, N m]."""
        return ca.Function('h', [self._q, self._dq] + self._extra, [self._h])

    @cached_property
    def energy(self) -> ca.Function:
        """(kinetic, potential) energy [J]."""
        return ca.Function('E', [self._q, self._dq] + self._extra, [self._T, self._V])

    @cached_property
    def com(self) -> ca.Function:
        """Whole-body centre of mass (x, z) [m]."""
        return ca.Function('com', [self._q] + self._extra, [self._com])

    @cached_property
    def com_jacobian(self) -> ca.Function:
        """d(COM)/dq (2 x nq) [m, m/rad]: the COM velocity is ``com_jacobian(q) @ dq``."""
        return ca.Function('com_J', [self._q] + self._extra, [ca.jacobian(self._com, self._q)])

    def point_expr(self, q, side: str, name: str):
        """Symbolic position (x, z) [m] of a named point of one leg (heel, mtp, toe, ...)."""
        return self._leg(q, side)['points'][name]

    def contact(self, side: str, name: str) -> ca.Function:
        """Function (q, dq) -> (phi, J, Jdot dq): position, Jacobian (2 x nq), J' q'."""
        key = (side, name)
        cache = self.__dict__.setdefault('_contacts', {})
        if key not in cache:
            q, dq = self._q, self._dq
            phi = self.point_expr(q, side, name)
            J = ca.jacobian(phi, q)
            jdot_dq = ca.jacobian(J @ dq, q) @ dq
            cache[key] = ca.Function(f'contact_{side}_{name}', [q, dq] + self._extra, [phi, J, jdot_dq])
        return cache[key]

    def relabel(self) -> np.ndarray:
        """Leg-swap matrix R (nq x nq): R q exchanges right and left joint coordinates."""
        R = np.eye(self.nq)
        n = self.nu // 2
        R[3:3 + n, 3:3 + n], R[3 + n:, 3 + n:] = 0, 0
        R[3:3 + n, 3 + n:] = np.eye(n)
        R[3 + n:, 3:3 + n] = np.eye(n)
        return R

    def forward_dynamics(self, q, dq, u) -> np.ndarray:
        """Unconstrained q'' for torques u [N m] (no contact): M^-1 (B u - h)."""
        M = np.array(self.mass_matrix(q))
        h = np.array(self.bias(q, dq)).ravel()
        return np.linalg.solve(M, self.B @ np.asarray(u, float) - h)

    def segment_points(self, q) -> dict[str, np.ndarray]:
        """Numeric joint and contact positions for drawing: name -> (x, z) [m]."""
        cache = self.__dict__.setdefault('_draw', None)
        if cache is None:
            qs = self._q
            names, exprs = ['head'], [qs[0:2] + _rot(qs[2], (0, self.p.hat_length))]
            for s in SIDES:
                for k, v in self._leg(qs, s)['points'].items():
                    if k != 'hip' or s == 'r':
                        names.append(k if k == 'hip' else f'{s}_{k}')
                        exprs.append(v)
            cache = (names, ca.Function('draw', [qs] + self._extra, [ca.horzcat(*exprs)]))
            self.__dict__['_draw'] = cache
        names, f = cache
        arr = np.array(f(q))
        return {n: arr[:, i] for i, n in enumerate(names)}

    def standing_pose(self) -> np.ndarray:
        """q with the walker upright, feet flat on z = 0."""
        q = np.zeros(self.nq)
        q[1] = self.p.leg_length
        return q
