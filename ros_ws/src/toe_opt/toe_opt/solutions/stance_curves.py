"""Stance-phase joint-angle curves of a solved step, as a gait lab plots them.

The step runs from left toe-off to right toe-off and the walk is periodic under the leg swap,
so the stance of the left leg is: its own joints from left heel strike (``t_LHS``) to the end
of the step, then, one step later, the same joints in the right leg's place (the right leg's
curve of this step). Stance therefore lasts ``2 T - t_LHS`` and is resampled to 0..100 %.

Angles in degrees, the walker's signs (see :mod:`toe_opt.model.walker`): hip > 0 flexion
(thigh relative to the trunk), knee < 0 flexion, ankle > 0 dorsiflexion (0: foot at a right
angle to the shank), toe > 0 dorsiflexion (0: toe in line with the foot).
"""
from __future__ import annotations

import numpy as np

from ..model.gait_domains import closing_index
from ..model.stiffness import DEG
from .solution import StepSolution

JOINTS = ('hip', 'knee', 'ankle', 'mtp')
STANCE_SAMPLES = 51          # 0, 2, ..., 100 % of stance


def _unique(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop repeated times (domain boundaries appear twice) keeping the first sample."""
    keep = np.concatenate([[True], np.diff(t) > 1e-12])
    return t[keep], y[keep]


def stance_curves(sol: StepSolution, samples: int = STANCE_SAMPLES) -> dict[str, np.ndarray]:
    """Joint -> angle [deg] at ``samples`` evenly spaced points of the stance phase (heel
    strike to toe-off). Keys ``hip``, ``knee``, ``ankle`` and, with toe joints, ``toe``."""
    T = sol.step_time_s
    ends = np.cumsum(sol.traj.durations)
    t_lhs = float(ends[closing_index(sol.domain_names, 'LHS')])
    t = np.concatenate(sol.traj.t)
    stance = 2 * T - t_lhs
    s = np.linspace(0.0, stance, samples)
    out = {}
    for j in JOINTS:
        names = [f'l_{j}', f'r_{j}']
        if names[0] not in sol.coord_names:
            continue
        left, right = (np.concatenate([q[sol.coord_names.index(n)] for q in sol.traj.q])
                       for n in names)
        tl, yl = _unique(t, left)
        tr, yr = _unique(t, right)
        # stance time s: left leg at t_LHS + s while that is in this step, then the right
        # leg's curve of this step (the left leg one step later) at s - (T - t_lhs)
        first = s <= T - t_lhs
        y = np.where(first, np.interp(t_lhs + s, tl, yl),
                     np.interp(s - (T - t_lhs), tr, yr))
        out['toe' if j == 'mtp' else j] = y / DEG
    return out
