"""Synthetic lab recordings from a trajectory-optimisation result, with known event times.

The optimal step (left toe-off to right toe-off) is repeated with the legs swapped every
other step (the walk is periodic under that swap) and shifted forward by the step length.
Positions between collocation points come from the cubic Hermite interpolant of q and q'
(the collocation's own representation). Markers: heel, MTP and toe tip of each foot and the
hip (``V.Sacral``), at +-``half_width`` sideways; ground reaction forces: the sum of each
foot's contact forces, one plate per foot, centre of pressure the force-weighted contact
point. Gaussian noise of chosen size is added. Event truth comes from the domain boundaries
(``source_id`` 'domain'), plus, for each heel-off, the time the heel actually leaves the
ground (``source_id`` 'heel_lift': the noise-free heel first rises ``LIFT_M`` above its
contact height). The two differ: the optimal walker's heel rests unloaded on the ground for
a few ms (4 ms on the shipped reference) after its contact force has gone, and a marker can
only see the lift.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from ..gait_event import GaitEvent
from ..io.lab_data import MarkerData, PlateData

# domain-closing event code -> (side of the unswapped step, event type)
_EVENT = {'RHO': ('right', 'heel_off'), 'LHS': ('left', 'heel_strike'),
          'LTS': ('left', 'foot_flat'), 'RTJO': ('right', 'toe_joint_off'),
          'RTO': ('right', 'toe_off'), 'LTO': ('left', 'toe_off'),
          'RTS': ('right', 'foot_flat')}
_SWAP = {'left': 'right', 'right': 'left'}
MARKER_POINTS = {'Heel': 'heel', 'MTP': 'mtp', 'Toe.Tip': 'toe'}
LEG_POINTS = {'Knee': 'knee', 'Ankle': 'ankle'}      # joint centres, with leg_markers
LIFT_M = 1e-4                   # heel above its contact height that counts as lifted [m]


@dataclass
class SyntheticRecording:
    markers: MarkerData
    plates: list[PlateData]
    truth: list[GaitEvent]


def _step_samples(sol, walker, t_query: np.ndarray) -> np.ndarray:
    """q at times within one step [0, T] (per-domain cubic Hermite on q, q')."""
    q = np.full((walker.nq, len(t_query)), np.nan)
    for d, (t, qd, dqd) in enumerate(zip(sol.traj.t, sol.traj.q, sol.traj.dq)):
        lo, hi = t[0], t[-1]
        sel = (t_query >= lo) & ((t_query < hi) if d < len(sol.traj.t) - 1 else (t_query <= hi))
        if sel.any() and hi > lo:
            q[:, sel] = CubicHermiteSpline(t, qd, dqd, axis=1)(t_query[sel])
    return q


def _heel_lift(sol, walker, side: str, t_release: float, resolution_s: float = 1e-4):
    """Step time [s] when the heel of ``side`` ('r'/'l') first rises ``LIFT_M`` above its
    height at ``t_release`` (its contact ending), within the step; None if it does not."""
    tq = np.arange(t_release, sol.step_time_s, resolution_s)
    if len(tq) < 2:
        return None
    q = _step_samples(sol, walker, tq)
    z = np.array([walker.segment_points(q[:, j])[f'{side}_heel'][1] for j in range(len(tq))])
    up = np.flatnonzero(z - z[0] > LIFT_M)
    if not len(up) or up[0] == 0:
        return None
    j = up[0]                                        # interpolate the crossing
    h0, h1 = z[j - 1] - z[0] - LIFT_M, z[j] - z[0] - LIFT_M
    return float(tq[j - 1] + (tq[j] - tq[j - 1]) * (-h0) / (h1 - h0))


def _foot_forces(sol, domain_contacts, walker, t_query):
    """Per side: (fx, fz, cop_x) at times within one step, linear between points."""
    out = {s: (np.zeros(len(t_query)), np.zeros(len(t_query)), np.full(len(t_query), np.nan))
           for s in ('r', 'l')}
    for d, (t, f, qd) in enumerate(zip(sol.traj.t, sol.traj.f, sol.traj.q)):
        last = d == len(sol.traj.t) - 1
        sel = (t_query >= t[0]) & ((t_query <= t[-1]) if last else (t_query < t[-1]))
        if not sel.any():
            continue
        row = 0
        per = {s: [[], [], []] for s in ('r', 'l')}       # fx rows, fz rows, contact x
        for c in domain_contacts[d]:
            x_pt = np.array([float(walker.contact(c.side, c.point)(qd[:, j], 0 * qd[:, j])[0][0])
                             for j in range(qd.shape[1])])
            if c.axes == 'xz':
                per[c.side][0].append(f[row]); row += 1
            per[c.side][1].append(f[row]); per[c.side][2].append(x_pt); row += 1
        for s, (fxs, fzs, xs) in per.items():
            if not fzs:
                continue
            fx = np.sum(fxs, axis=0) if fxs else np.zeros(len(t))
            fz = np.sum(fzs, axis=0)
            cop = np.sum([a * b for a, b in zip(fzs, xs)], axis=0) / np.where(fz > 1e-9, fz, 1)
            out[s][0][sel] = np.interp(t_query[sel], t, fx)
            out[s][1][sel] = np.interp(t_query[sel], t, fz)
            out[s][2][sel] = np.interp(t_query[sel], t, cop)
    return out


def synthesize(sol, walker, domain_contacts, steps: int = 8, marker_rate_hz: float = 100.0,
               plate_rate_hz: float = 1000.0, marker_noise_m: float = 0.0005,
               force_noise_n: float = 2.0, half_width_m: float = 0.1, t0_s: float = 0.0,
               seed: int = 0, leg_markers: bool = False,
               heel_marker_m: tuple[float, float] = (0.0, 0.0),
               placement_m: float = 0.0) -> SyntheticRecording:
    """``steps`` steps of the optimal gait as markers + two plates + true events;
    ``leg_markers``: also knee and ankle joint centres (for methods that need leg angles).

    ``heel_marker_m``: (behind, above) [m] the heel contact point, in the foot's frame
    (along and normal to its heel-MTP line), where the heel marker sits, as a marker on the
    back of the calcaneus does. With the foot pitched toes-up at heel strike it sits lower
    than in flat foot, so it rises as the foot rotates flat (the loading-response "dip" of
    real recordings). ``placement_m``: every marker is off its point by a constant offset,
    normal with this sigma in x and z [m]."""
    rng = np.random.default_rng(seed)
    T = sol.step_time_s
    L = float(walker.com(sol.traj.q[-1][:, -1])[0] - walker.com(sol.traj.q[0][:, 0])[0])
    R = walker.relabel()
    duration = steps * T
    tm = np.arange(0.0, duration, 1.0 / marker_rate_hz)
    tp = np.arange(0.0, duration, 1.0 / plate_rate_hz)
    points = dict(MARKER_POINTS, **(LEG_POINTS if leg_markers else {}))
    names = ['V.Sacral'] + [f'{p}.{m}' for p in ('R', 'L') for m in points]
    pos = np.zeros((len(tm), len(names), 3))
    force = {s: np.zeros((len(tp), 3)) for s in ('r', 'l')}
    cop = {s: np.full((len(tp), 3), np.nan) for s in ('r', 'l')}
    truth = []
    edges = np.concatenate([[0.0], np.cumsum(sol.traj.durations)])
    # events of one unswapped step: (time in the step [s], side, type, source_id)
    step_events = []
    for name, t_end in zip(sol.domain_names, edges[1:]):
        for code in name.split('_')[1].split('+'):          # 'RHO+LHS': both at t_end
            if code in _EVENT and t_end < T - 1e-12 or code == 'RTO':
                side, typ = _EVENT[code]
                step_events.append((float(t_end), side, typ, 'domain'))
                lift = _heel_lift(sol, walker, side[0], t_end) if typ == 'heel_off' else None
                if lift is not None:
                    step_events.append((lift, side, typ, 'heel_lift'))
    for k in range(steps):
        swap = k % 2 == 1
        sm = (tm >= k * T) & (tm < (k + 1) * T)
        q = _step_samples(sol, walker, tm[sm] - k * T)
        if swap:
            q = R @ q
        q[0] += k * L
        for i in np.flatnonzero(sm):
            j = i - np.flatnonzero(sm)[0]
            pts = walker.segment_points(q[:, j])
            pos[i, 0] = (pts['hip'][0], 0.0, pts['hip'][1])
            col = 1
            for side, y in (('r', -half_width_m), ('l', half_width_m)):
                for m, pt in points.items():
                    xz = np.asarray(pts[f'{side}_{pt}'], float)[:2]
                    if pt == 'heel' and any(heel_marker_m):
                        u = np.asarray(pts[f'{side}_mtp'], float)[:2] - xz
                        u /= np.linalg.norm(u)
                        xz = xz - heel_marker_m[0] * u + heel_marker_m[1] * np.array([-u[1],
                                                                                       u[0]])
                    pos[i, col] = (xz[0], y, xz[1])
                    col += 1
        sp = (tp >= k * T) & (tp < (k + 1) * T)
        ff = _foot_forces(sol, domain_contacts, walker, tp[sp] - k * T)
        for s in ('r', 'l'):
            dst = {'r': 'l', 'l': 'r'}[s] if swap else s
            fx, fz, cx = ff[s]
            force[dst][sp, 0], force[dst][sp, 2] = fx, fz
            y = -half_width_m if dst == 'r' else half_width_m
            cop[dst][sp] = np.stack([cx + k * L, np.full(len(cx), y), np.zeros(len(cx))], 1)
        truth += [GaitEvent(t0_s + k * T + t_ev, _SWAP[side] if swap else side, typ,
                            'simulation', 1.0, sid) for t_ev, side, typ, sid in step_events]
    if placement_m:
        off = rng.normal(0.0, placement_m, (len(names), 3))
        off[:, 1] = 0.0
        pos += off[None]
    pos += rng.normal(0.0, marker_noise_m, pos.shape)
    markers = MarkerData(tm + t0_s, np.arange(len(tm)), names, pos)
    plates = []
    for s, name in (('r', 'plate_0'), ('l', 'plate_1')):      # as imported from .mot files
        f = force[s] + rng.normal(0.0, force_noise_n, force[s].shape)
        c = np.where((force[s][:, 2] > 1e-9)[:, None], cop[s], np.nan)
        plates.append(PlateData(name, tp + t0_s, f, c, np.zeros_like(f), np.zeros(len(tp))))
    # the last step's RTO/LTO closes the recording exactly at its end: not observable
    truth = [e for e in truth if e.time_s < t0_s + duration - 1e-9]
    return SyntheticRecording(markers, plates, sorted(truth))
