"""Speed homotopy: the speeds a speed-matched solve steps through from its seed's own speed.

A warm start follows a small change of the matched speed [m/s]; a jump of 0.2 m/s from a
seed often does not converge. The seed's speed is scaled to the new body by dynamic
similarity (v ~ sqrt(height)).
"""
from __future__ import annotations

import math

from ..model.anthropometry import Anthropometry
from ..model.walker import Walker
from ..solutions.reference import start_from
from ..solutions.solution import StepSolution

SPEED_STEP_M_S = 0.05       # largest speed change per homotopy step


def seed_speed(seed: StepSolution, params: Anthropometry) -> float:
    """The seed's mean speed [m/s] scaled to ``params``' height."""
    v = seed.step_length_m(Walker(seed.params)) / seed.step_time_s
    return v * math.sqrt(params.height_m / seed.params.height_m)


def speed_ramp(seed: StepSolution, params: Anthropometry, target: float,
               step: float = SPEED_STEP_M_S) -> list[float]:
    """Speeds [m/s] from the seed's own (scaled) to ``target`` in steps of at most ``step``,
    ending exactly at ``target``."""
    v0 = seed_speed(seed, params)
    n = max(1, int(math.ceil(abs(target - v0) / step - 1e-9)))
    return [v0 + (target - v0) * (i + 1) / n for i in range(n - 1)] + [float(target)]


def solve_along_ramp(pb, seed: StepSolution, target: float, progress=None,
                     stop=lambda: False):
    """Solve the speed-matched ``pb`` at ``target`` [m/s]: from ``seed`` (any sequence or toe
    model of the walker) at the first ramp speed, then warm from each result. Stops at the
    first failure or when ``stop()``; returns the last (trajectory, stats)."""
    traj = stats = None
    for i, v in enumerate(speed_ramp(seed, pb.p, target)):
        pb.match_speed(v)
        if i == 0:
            start_from(pb, seed, dual=False, nearby=True)     # as model_study's first step
        else:
            pb.warm_start(traj, pb.p)
        traj, stats = pb.solve(progress)
        if not stats['success'] or stop():
            break
    return traj, stats
