"""Which non-physical bounds a solved step sits on: the travel and step-time bounds it was
solved with, the minimum domain durations, a double-support probe's cap and the mesh's
acceleration limits. A result that
leans on one of them is shaped by the transcription, not by the physics, and says so.
Lengths [m], times [s], accelerations [m/s^2, rad/s^2]; ``sol`` is a
:class:`.solution.StepSolution`.
"""
from __future__ import annotations

import math

import numpy as np


def active_bounds(sol, walker, tol: float = 1e-4) -> list[str]:
    """Non-physical bounds the solution sits on: the travel and step-time bounds it was
    solved with (``stats['gait_bounds']``; older files: the options'), minimum domain
    durations and the mesh's acceleration limits."""
    o = sol.options
    b = sol.stats.get('gait_bounds') or {
        'travel_min_m': o.get('min_travel_m', -math.inf),
        'step_time_max_s': o.get('max_step_time_s', math.inf)}
    L, T = sol.step_length_m(walker), sol.step_time_s
    out = []
    if L <= b.get('travel_min_m', -math.inf) + tol:
        out.append(f'min travel {b["travel_min_m"]:g} m')
    if L >= b.get('travel_max_m', math.inf) - tol:
        out.append(f'max travel {b["travel_max_m"]:g} m')
    if T <= b.get('step_time_min_s', -math.inf) + tol:
        out.append(f'min step time {b["step_time_min_s"]:g} s')
    if T >= b.get('step_time_max_s', math.inf) - tol:
        out.append(f'max step time {b["step_time_max_s"]:g} s')
    if 'min_domain_time_s' in o:
        lows = {n: (o.get('min_domain_times') or {}).get(n, o['min_domain_time_s'])
                for n in sol.domain_names}
        out += [f'min domain time {lows[n]:g} s ({n})'
                for n, T in zip(sol.domain_names, sol.traj.durations)
                if T <= lows[n] + tol]
    cap = o.get('max_double_support_s') or 0.0
    if cap > 0 and sol.double_support_s >= cap - tol:
        out.append(f'max double support {cap:g} s')
    return out + acceleration_bounds(sol)


def acceleration_bounds(sol, rel_tol: float = 1e-3) -> list[str]:
    """Coordinates whose acceleration reaches the transcription's limit somewhere
    (``max_base_accel_m_s2`` for x, z; ``max_joint_accel_rad_s2`` for the rest): a mesh
    device, not physics, so a result that leans on it says so."""
    o = sol.options
    if 'max_joint_accel_rad_s2' not in o:
        return []
    out = []
    for i, name in enumerate(sol.coord_names):
        lim, unit = (o['max_base_accel_m_s2'], 'm/s^2') if i < 2 else \
            (o['max_joint_accel_rad_s2'], 'rad/s^2')
        if any(float(np.max(np.abs(a[i]))) >= lim * (1 - rel_tol) for a in sol.traj.ddq):
            out.append(f'max acceleration {lim:g} {unit} ({name})')
    return out
