"""Options of the step NLP and the numeric trajectory a solve returns (SI units)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class SolveOptions:
    """Transcription and solver options (SI units)."""

    nodes_per_domain: int = 11          # odd: 2K + 1 collocation points per domain
    # points of each domain in sequence order (odd, >= 3), overriding nodes_per_domain;
    # empty: every domain gets nodes_per_domain (see allocate_points)
    domain_points: tuple = ()
    min_travel_m: float = 0.6           # d_min of Eq. 10 (COM travel over the step)
    max_step_time_s: float = 0.7        # upper bound on the step duration
    min_domain_time_s: float = 0.02
    # per-domain minimum durations overriding min_domain_time_s, e.g. {'RHO_LHS': 0.1}
    min_domain_times: dict = field(default_factory=dict)
    # a probe, not a model: the domains with both feet on the ground last at most this long
    # per step [s] (0: no bound); an optimum on it reports it as an active bound
    max_double_support_s: float = 0.0
    friction: float = 0.8
    torque_limit_nm: float = 400.0
    max_iter: int = 3000
    max_wall_time_s: float = 0.0        # IPOPT wall-clock limit per solve (0: none)
    tol: float = 1e-6
    print_level: int = 0                # IPOPT print level (progress comes via callback)
    toe_stiffness_lock: bool = False    # 9-link: hold the toe joints at 0 (continuation)
    toe: str = 'actuated'               # toe model: actuated / passive / per-domain
    sequence: str = 'paper'             # contact sequence (model.gait_domains.SEQUENCES)
    objective: str = 'effort'           # transcription.OBJECTIVES
    work_weight: float = 0.0            # objective 'effort+work-per-distance': weight [N s]
    # ... and negative (braking) joint work charged at this fraction of positive work's rate
    negative_work_ratio: float = 0.0
    # activation time constant tau [s] of the muscles' drive (collocation.excitation): when
    # > 0 the effort is that of the drive, sum u^2 + tau^2 (du/dt)^2, and the charged
    # torques are continuous across domains and the step's wrap (0: the paper's effort)
    torque_rate_time_s: float = 0.0
    # the effort's integrand (collocation.effort): 'squared' sum u^2 (the paper) or
    # 'absolute' sum |u| (smoothed), each dt / m g
    effort_norm: str = 'squared'
    speed_matched: bool = False         # mean speed held at StepProblem.match_speed(v)
    # manifold corrections gamma (see _interval_function): bounded by what Hermite-Simpson
    # integration error can be, and charged in the cost so that the optimiser gains nothing
    # from them (unbounded, they acted as free impulses)
    gamma_limit_m: float = 1e-3         # position rows [m]
    gamma_limit_m_s: float = 1e-3       # velocity rows [m/s]
    gamma_weight: float = 1e3           # cost weight on sum gamma^2 (gamma in m, m/s)
    # accelerations the mesh resolves (a 0.2 kg swing toe otherwise whips between points)
    max_joint_accel_rad_s2: float = 300.0   # pitch and joint angles
    max_base_accel_m_s2: float = 30.0       # hip point x, z
    # the swinging foot clears the floor in the first domain (from its third point on):
    # without it the effort optimum drags the toe and glides the heel along z = 0 (a trip)
    swing_clearance_m: float = 0.01
    # where (collocation.swing_clearance): 'points' (the first domain's points from the third
    # on: the mesh sets the times) or 'envelope' (c 4 s (1 - s) over the swing's time fraction s)
    swing_clearance_rule: str = 'points'
    # a damper beside the spring toe (model.toe_models): tau = -k theta - b theta' [N m s/rad]
    toe_damping_nm_s_per_rad: float = 0.0
    # how the NLP's derivatives are made: 'blocks' (nlp_derivatives: each point and interval
    # Function differentiated once, a few seconds) or 'casadi' (CasADi differentiates the
    # whole SX-expanded NLP: the same numbers, about ten times the set-up)
    derivatives: str = 'blocks'
    joint_bounds: dict = field(default_factory=lambda: {
        'pitch': (-0.6, 0.6), 'hip': (-1.2, 1.6), 'knee': (-2.2, 0.0),
        'ankle': (-0.9, 0.7), 'mtp': (-0.3, 1.2)})


def domain_point_counts(opt: SolveOptions, n_domains: int) -> list[int]:
    """Collocation points of each of ``n_domains`` domains under ``opt`` (ValueError if
    ``domain_points`` has another length or a count that is even or below 3)."""
    pts = [int(n) for n in opt.domain_points] or [int(opt.nodes_per_domain)] * n_domains
    if len(pts) != n_domains:
        raise ValueError(f'domain_points has {len(pts)} counts for {n_domains} domains')
    if any(n < 3 or n % 2 == 0 for n in pts):
        raise ValueError(f'points per domain must be odd and >= 3, got {pts}')
    return pts


def allocate_points(durations, total_intervals: int) -> tuple[int, ...]:
    """Points per domain (2K + 1) that share ``total_intervals`` Hermite-Simpson intervals
    in proportion to the domain durations [s] (largest remainders; at least one interval
    each): one time step over the whole step instead of one count per domain, whatever
    the domains last."""
    d = np.maximum(np.asarray(durations, float), 0.0)
    n = len(d)
    if n == 0 or total_intervals < n:
        raise ValueError(f'{total_intervals} intervals cannot cover {n} domains')
    share = d / d.sum() * total_intervals if d.sum() > 0 else np.full(n, total_intervals / n)
    k = np.maximum(np.floor(share).astype(int), 1)
    while k.sum() > total_intervals:
        over = np.where(k > 1, k - share, -np.inf)
        k[np.argmax(over)] -= 1
    while k.sum() < total_intervals:
        k[np.argmax(share - k)] += 1
    return tuple(int(2 * x + 1) for x in k)


@dataclass
class Trajectory:
    """Numeric solution, per domain arrays with one column per collocation point."""

    t: list[np.ndarray]
    q: list[np.ndarray]
    dq: list[np.ndarray]
    ddq: list[np.ndarray]
    u: list[np.ndarray]
    f: list[np.ndarray]
    durations: np.ndarray
    x: np.ndarray | None = None        # the whole NLP decision vector (for exact warm starts)
    lam_g: np.ndarray | None = None    # constraint multipliers at the solution
    gamma: list[np.ndarray] | None = None      # manifold corrections per domain (4 nc x K)
    impulses: list[np.ndarray] | None = None   # per impact event, rows of the next domain [N s]
    stiffness: np.ndarray | None = None   # spring toe models: k [N m/rad] (1 or per domain)
