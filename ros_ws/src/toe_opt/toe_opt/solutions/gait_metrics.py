"""Gait-cycle figures of a solved step, in the terms a gait lab reports them.

The step runs from left toe-off (LTO) to right toe-off (RTO) and the walk is periodic under
the leg swap, so one gait cycle of a foot is two steps (2 T). The left foot strikes at LHS
(time ``t_LHS`` into the step), lifts its heel one step after the right heel did (``T +
t_RHO``) and leaves the ground at the end of the next step (``2 T``). Hence, as fractions of
the gait cycle from heel strike: heel-off ``(T + t_RHO - t_LHS) / 2T``, stance
``(2T - t_LHS) / 2T``. Toe figures cover both toes over one step, which by symmetry is one
gait cycle of one toe.
"""
from __future__ import annotations

import math

import numpy as np

from ..collocation.hermite_simpson import simpson_weights
from .solution import StepSolution
from ..model.gait_domains import closing_index
from ..model.stiffness import DEG


def _event_time(sol: StepSolution, event: str) -> float:
    """Time [s] into the step of ``event`` (the end of the domain it closes)."""
    try:
        i = closing_index(sol.domain_names, event)
    except ValueError:
        raise ValueError(f'the {sol.model} step has no {event} event') from None
    return float(np.sum(sol.traj.durations[:i + 1]))


def gait_metrics(sol: StepSolution, walker) -> dict:
    """Heel-off and stance (% gait cycle), stance time [s], step length [m], speed [m/s], and
    for the 9-link walker the peak toe angle [deg], peak |toe torque| [N m] and the net toe
    joint work over a gait cycle [J] (positive: the joint adds energy; ~0 for a spring)."""
    T = sol.step_time_s
    L = sol.step_length_m(walker)
    t_rho, t_lhs = _event_time(sol, 'RHO'), _event_time(sol, 'LHS')
    out = {'heel_off_pct_gait_cycle': 100.0 * (T + t_rho - t_lhs) / (2 * T),
           'stance_pct_gait_cycle': 100.0 * (2 * T - t_lhs) / (2 * T),
           'stance_time_s': 2 * T - t_lhs, 'step_length_m': L, 'speed_m_s': L / T,
           'peak_toe_angle_deg': None, 'peak_toe_torque_nm': None, 'toe_work_j': None}
    toes = [i for i, n in enumerate(sol.coord_names) if n.endswith('_mtp')]
    if not toes:
        return out
    angle, torque, work = 0.0, 0.0, 0.0
    for q, dq, u, Td in zip(sol.traj.q, sol.traj.dq, sol.traj.u, sol.traj.durations):
        w = simpson_weights(q.shape[1]) * Td / ((q.shape[1] - 1) // 2)
        for i in toes:
            angle = max(angle, float(np.max(q[i])))
            torque = max(torque, float(np.max(np.abs(u[i - 3]))))
            work += float(np.sum(w * u[i - 3] * dq[i]))
    out.update(peak_toe_angle_deg=angle / DEG, peak_toe_torque_nm=torque, toe_work_j=work)
    return out


def finite_or_none(v):
    """JSON-friendly number: None for NaN / inf / None."""
    return None if v is None or not math.isfinite(v) else float(v)
