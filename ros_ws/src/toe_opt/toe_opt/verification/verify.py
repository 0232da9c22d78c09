"""Independent continuous-time check of a solved step: does it obey Newton between the points?

A converged NLP only says the *transcription* is satisfied. This module re-checks a saved
solution with code the NLP never sees (no defects, no corrections, no multipliers; only the
walker's mass distribution, its equations of motion and the stored arrays):

(a) **Momentum.** Over every Hermite-Simpson interval [a, b] of length h, the whole-body linear
    momentum change ``m (v_com(b) - v_com(a))`` (COM velocity from q, q') must equal the
    Simpson integral of the contact forces minus ``m g h`` (the forces are quadratic between
    the points, so Simpson is exact for them). At impacts the momentum jump must equal the
    impulse the new contacts can give (least squares from the velocity jump, normal impulse
    >= 0). Reported as unexplained whole-body velocity [m/s].
(b) **Energy.** Per domain ``E(end) - E(start)`` against the Simpson integral of the joint
    power ``u . q'_joints`` (held contacts do no work); over the periodic step the actuator
    work balances the impact losses. Residual as a fraction of the absolute actuator work.

(c) **Forward simulation.** The constrained dynamics
    ``[M -J^T; J 0] [q''; F] = [B u - h; -J' q']`` integrated by ``scipy.integrate.solve_ivp``
    (DOP853, rtol 1e-10) with the torques interpolated as Hermite-Simpson assumes (quadratic
    through knot, midpoint, knot), from every knot's state to the next knot: the COM position
    and velocity gaps there are the transcription's local error. Open loop over a whole
    domain the same simulation is judged only where the domain is short against its fastest
    unstable mode: the walkers' linearised constrained dynamics have modes growing at 15-45 /s
    (a loaded foot balanced on a contact point, a loaded bent knee), so over a 0.3 s domain
    any local error, however small, grows 200-1e4 fold. Those domains get the growth rate and
    their open-loop end error reported (``details.forward_simulation``), not judged. The COM
    cannot show a light segment's error (a swinging toe's), so every angular coordinate's
    knot-to-knot gap is judged too, against a loose limit that catches gross errors only
    (``Limits.shot_angle_rad``, ``shot_rate_rad_s``); each coordinate's worst gap is in
    ``details.forward_simulation_coordinate_gaps``.
(d) **Contacts between the points.** The state resampled with the Hermite-Simpson cubic
    (``samples_per_interval`` per interval): held points must not move, free points must not
    penetrate the ground (z >= 0), forces must stay in the friction cone with normal force >= 0.

``verified`` needs every check within its :class:`checks.Limits`. The numeric dynamics and
the forward simulation are in :mod:`.constrained_dynamics`.
"""
from __future__ import annotations

import math

import numpy as np

from ..model.anthropometry import G
from ..errors import VerificationError
from ..model.gait_domains import Domain
from ..collocation.hermite_simpson import interpolate, simpson_weights
from ..model.walker import SIDES, CONTACT_POINTS, Walker
from .checks import Check, Limits, Verification
from .constrained_dynamics import (com_gap, domain_dynamics, forward_simulation, quadratic_at,
                                   unstable_rate)


def _worst(values: dict) -> tuple[float, str]:
    if not values:
        return 0.0, ''
    k = max(values, key=lambda key: values[key])
    return float(values[k]), k


def _matched_domains(sol) -> tuple[Domain, ...]:
    """The solution's domains (StepSolution.domains), as a VerificationError if its domain
    names are no known sequence."""
    try:
        return sol.domains
    except ValueError as exc:
        raise VerificationError(str(exc)) from None


def verify_solution(sol, limits: Limits | None = None) -> Verification:
    """Check a :class:`~toe_opt.solutions.solution.StepSolution`; see the module docstring."""
    lim = limits or Limits()
    doms = _matched_domains(sol)
    tr = sol.traj
    for key in ('q', 'dq', 'ddq', 'u', 'f'):
        if any(not np.all(np.isfinite(a)) for a in getattr(tr, key)):
            raise VerificationError(f'solution has non-finite {key}')
    w = Walker(sol.params)
    if list(w.coord_names) != list(sol.coord_names):
        raise VerificationError('coordinate names do not match the model')
    for d, dom in enumerate(doms):
        M = tr.q[d].shape[1]
        shapes = {'q': (w.nq, M), 'dq': (w.nq, M), 'ddq': (w.nq, M), 'u': (w.nu, M),
                  'f': (dom.n_constraints, M)}
        for key, want in shapes.items():
            got = np.shape(getattr(tr, key)[d])
            if got != want or M < 3 or M % 2 == 0:
                raise VerificationError(f'{dom.name}: {key} has shape {got}, expected {want} '
                                        f'with an odd number (>= 3) of points')
    m = sol.params.total_mass
    mg = m * G
    dyn = [domain_dynamics(w, d) for d in doms]
    com = lambda q: np.array(w.com(q)).ravel()                          # noqa: E731
    vcom = lambda q, dq: np.array(w.com_jacobian(q)).reshape(2, -1) @ dq  # noqa: E731
    energy = lambda q, dq: float(sum(float(e) for e in w.energy(q, dq)))  # noqa: E731

    mom, mom_detail = {}, []
    fz_total, t_total = 0.0, 0.0
    energy_res, work_abs, work_net = {}, 0.0, 0.0
    sim_pos, sim_vel, sim_detail = {}, {}, []
    joint_q, joint_dq = np.zeros(w.nq), np.zeros(w.nq)
    angles = [i for i, n in enumerate(w.coord_names) if n not in ('x', 'z')]
    sim_ang, sim_rate = {}, {}
    held, pen, cone = {}, {}, {}
    for d, dom in enumerate(doms):
        q, dq, ddq, u, f = (np.asarray(getattr(tr, k)[d], float)
                            for k in ('q', 'dq', 'ddq', 'u', 'f'))
        T = float(tr.durations[d])
        M = q.shape[1]
        K = (M - 1) // 2
        h = T / K
        rows = dom.force_rows
        layout = dom.force_layout()
        ix = [i for i, r in enumerate(rows) if r[2] == 'x']
        iz = [i for i, r in enumerate(rows) if r[2] == 'z']
        Fx, Fz = f[ix].sum(axis=0), f[iz].sum(axis=0)
        # (a) momentum per interval
        for k in range(K):
            a, mid, b = 2 * k, 2 * k + 1, 2 * k + 2
            dp = m * (vcom(q[:, b], dq[:, b]) - vcom(q[:, a], dq[:, a]))
            imp = h / 6 * np.array([Fx[a] + 4 * Fx[mid] + Fx[b],
                                    Fz[a] + 4 * Fz[mid] + Fz[b]]) - np.array([0, mg * h])
            err = (dp - imp) / m
            mom[f'{dom.name} interval {k}'] = float(np.linalg.norm(err))
            mom_detail.append({'domain': dom.name, 'interval': k,
                               'unexplained_m_s': err.tolist()})
        wts = simpson_weights(M) * h
        fz_total += float(np.sum(wts * Fz))
        t_total += T
        # (b) energy per domain
        power = np.sum(u * dq[3:], axis=0)
        W = float(np.sum(wts * power))
        work_abs += float(np.sum(wts * np.abs(power)))
        work_net += W
        dE = energy(q[:, -1], dq[:, -1]) - energy(q[:, 0], dq[:, 0])
        energy_res[dom.name] = dE - W
        # (c) forward simulation with the torques as the transcription interpolates them:
        # from every knot to the next (the gap is the local error), and open-loop over the
        # whole domain (reported with the growth rate of its fastest unstable mode)
        ends, open_end = forward_simulation(dyn[d], u, h, K, q, dq)
        for k, y in enumerate(ends):
            key = f'{dom.name} interval {k}'
            sim_pos[key], sim_vel[key] = com_gap(w, com, vcom, y, q, dq, 2 * k + 2)
            if y is None:           # the simulation failed: the COM gap is already inf
                sim_ang[key] = sim_rate[key] = math.inf
                continue
            gq = np.abs(y[:w.nq] - q[:, 2 * k + 2])
            gdq = np.abs(y[w.nq:] - dq[:, 2 * k + 2])
            np.maximum(joint_q, gq, out=joint_q)
            np.maximum(joint_dq, gdq, out=joint_dq)
            iq, idq = max(angles, key=lambda i: gq[i]), max(angles, key=lambda i: gdq[i])
            sim_ang[f'{w.coord_names[iq]}, {key}'] = float(gq[iq])
            sim_rate[f'{w.coord_names[idq]}, {key}'] = float(gdq[idq])
        ep, ev = com_gap(w, com, vcom, open_end, q, dq, 2 * K)
        rate = unstable_rate(w, dyn[d], q[:, M // 2], dq[:, M // 2], u[:, M // 2])
        sim_detail.append({'domain': dom.name, 'open_loop_com_position_error_m': ep,
                           'open_loop_com_velocity_error_m_s': ev,
                           'fastest_unstable_rate_1_s': rate,
                           'open_loop_amplification': float(np.exp(rate * T))})
        # (d) contacts between the points
        S = lim.samples_per_interval
        s = np.linspace(0.0, 1.0, S + 1)
        held_pts = {(sd, pt) for sd, pt, _ in rows}
        phi0 = dyn[d].rows(q[:, 0], dq[:, 0])[2]
        worst_held = worst_pen = worst_cone = 0.0
        for k in range(K):
            a, mid, b = 2 * k, 2 * k + 1, 2 * k + 2
            qs = interpolate(q[:, a, None], dq[:, a, None], dq[:, mid, None], dq[:, b, None],
                             h, s[None, :])
            fs = quadratic_at(f[:, a], f[:, mid], f[:, b], s)
            for j in range(qs.shape[1]):
                qj = qs[:, j]
                worst_held = max(worst_held, float(np.max(np.abs(
                    dyn[d].rows(qj, 0 * qj)[2] - phi0))) if rows else 0.0)
                for sd in SIDES:
                    for pt in CONTACT_POINTS:
                        if (sd, pt) not in held_pts:
                            z = float(np.array(w.contact(sd, pt)(qj, 0 * qj)[0])[1, 0])
                            worst_pen = max(worst_pen, -z)
                for sd in SIDES:
                    zi, xi = layout[sd]['z'], layout[sd]['x']
                    if not zi:
                        continue
                    fz = float(np.sum(fs[zi, j]))
                    viol = max([-float(fs[i, j]) for i in zi]
                               + [abs(float(fs[i, j])) - lim.friction * fz for i in xi] + [0.0])
                    worst_cone = max(worst_cone, viol / mg)
        held[dom.name], pen[dom.name], cone[dom.name] = worst_held, max(worst_pen, 0.0), worst_cone
    # impacts and other events
    impact_loss = 0.0
    for d, dom in enumerate(doms[:-1]):
        qm, dqm = tr.q[d][:, -1], tr.dq[d][:, -1]
        dqp = tr.dq[d + 1][:, 0]
        dp = m * (vcom(qm, dqp) - vcom(qm, dqm))
        nxt = dyn[d + 1]
        Mm, _, _, Jn, _ = nxt.rows(qm, dqm)
        lam = np.linalg.lstsq(Jn.T, Mm @ (dqp - dqm), rcond=None)[0] if dom.impact \
            else np.zeros(nxt.nc)
        rows = doms[d + 1].force_rows
        P = np.array([sum(lam[i] for i, r in enumerate(rows) if r[2] == ax) for ax in 'xz'])
        err = (dp - P) / m
        gen = Mm @ (dqp - dqm) - Jn.T @ lam
        neg = max([0.0] + [-float(lam[i]) for i, r in enumerate(rows) if r[2] == 'z'])
        key = f'event {dom.event}'
        mom[key] = float(max(np.linalg.norm(err), np.max(np.abs(gen[:2])) / m, neg / m))
        fz_total += float(P[1])
        mom_detail.append({'event': dom.event, 'impulse_ns': lam.tolist(),
                           'unexplained_m_s': err.tolist(),
                           'generalised_residual': float(np.max(np.abs(gen)))})
        jump = energy(qm, dqp) - energy(qm, dqm)
        if dom.impact:
            impact_loss += jump
        energy_res[key] = 0.0 if dom.impact else jump
    # periodicity closes the cycle: the step's end state is the start state relabelled
    R = w.relabel()
    q0, dq0 = tr.q[0][:, 0], tr.dq[0][:, 0]
    qe, dqe = tr.q[-1][:, -1], tr.dq[-1][:, -1]
    cycle = energy(qe, dqe) - energy(q0, dq0)
    e_res = sum(abs(v) for v in energy_res.values())
    periodic = float(max(np.max(np.abs((R @ qe)[1:] - q0[1:])), np.max(np.abs(R @ dqe - dq0))))
    mv, mw = _worst(mom)
    pv, pw = _worst(sim_pos)
    vv, vw = _worst(sim_vel)
    av, aw = _worst(sim_ang)
    rv, rw = _worst(sim_rate)
    hv, hw = _worst(held)
    nv, nw = _worst(pen)
    cv, cw = _worst(cone)
    judged = [x for x in sim_detail if x['open_loop_amplification'] <= lim.max_amplification]
    dpv, dpw = _worst({x['domain']: x['open_loop_com_position_error_m'] for x in judged})
    dvv, dvw = _worst({x['domain']: x['open_loop_com_velocity_error_m_s'] for x in judged})
    checks = [
        Check('momentum balance', mv, lim.momentum_m_s, 'm/s', mw),
        Check('energy residual', e_res / work_abs if work_abs > 0 else math.inf,
              lim.energy_fraction, '', ''),
        Check('forward simulation: COM position', pv, lim.shot_position_m, 'm', pw),
        Check('forward simulation: COM velocity', vv, lim.shot_velocity_m_s, 'm/s', vw),
        Check('forward simulation: joint angles', av, lim.shot_angle_rad, 'rad', aw),
        Check('forward simulation: joint rates', rv, lim.shot_rate_rad_s, 'rad/s', rw),
        Check('open-loop domain end: COM position', dpv, lim.com_position_m, 'm', dpw),
        Check('open-loop domain end: COM velocity', dvv, lim.com_velocity_m_s, 'm/s', dvw),
        Check('held contacts between points', hv, lim.held_drift_m, 'm', hw),
        Check('penetration between points', nv, lim.penetration_m, 'm', nw),
        Check('friction cone / unilateral', cv, lim.force_fraction, 'BW', cw),
    ]
    details = {
        'momentum': mom_detail, 'forward_simulation': sim_detail,
        # the worst knot-to-knot gap of each coordinate [m or rad, m/s or rad/s]
        'forward_simulation_coordinate_gaps': {
            name: {'position': float(a), 'velocity': float(b)}
            for name, a, b in zip(w.coord_names, joint_q, joint_dq)},
        'energy': {'actuator_work_abs_j': work_abs, 'actuator_work_net_j': work_net,
                   'impact_loss_j': impact_loss, 'cycle_energy_change_j': cycle,
                   'residual_j': energy_res},
        'vertical_support_fraction': (fz_total / (mg * t_total)) if t_total > 0 else math.nan,
        'periodicity_error': periodic,
    }
    return Verification(checks, details)
