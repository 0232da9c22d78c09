"""What the optimizer node is asked for: requests (subject, model, options), their validation,
and the state of a job in the solver worker. ROS-free."""
from __future__ import annotations

import math
import os
import threading
from dataclasses import dataclass, field, replace

from .collocation.options import SolveOptions
from .model.anthropometry import MODELS, Anthropometry
from .model.gait_domains import sequences_for
from .model.toe_models import TOE_MODELS
from .solutions.solution_cache import solution_key
from .solve_worker import SolveJob


def default_cache() -> str:
    home = os.environ.get('ROS_HOME', os.path.join(os.path.expanduser('~'), '.ros'))
    return os.path.join(home, 'toetune', 'solutions')


@dataclass
class Request:
    """One requested optimisation (a subject for a model and mesh)."""

    model: str
    height_m: float
    mass_kg: float
    options: SolveOptions
    speed_m_s: float | None = None    # walking speed held by a speed-matched solve [m/s]

    def params(self) -> Anthropometry:
        return Anthropometry.from_subject(self.height_m, self.mass_kg, self.model)

    def key(self) -> str:
        return solution_key(self.params(), self.options, self.speed_m_s)

    def passive_key(self) -> str | None:
        """Cache key of the free-k passive spring solve that goes with this request."""
        if self.model != '9link' or self.options.toe == 'passive':
            return None
        return solution_key(self.params(), replace(self.options, toe='passive'),
                            self.speed_m_s)


def gait_options(options: SolveOptions, model: str, sequence: str,
                 speed_m_s: float) -> tuple[SolveOptions, float | None]:
    """Options and matched speed of a request: ``speed_m_s`` > 0 holds that mean walking
    speed with the effort per metre (step time and length free); 0 keeps the paper's
    formulation. ``sequence``: a contact sequence of the model (gait_domains.SEQUENCES)."""
    if sequence not in sequences_for(model):
        raise ValueError(f'unknown contact sequence {sequence!r} for the {model} model; '
                         f'expected one of {sequences_for(model)}')
    if not (isinstance(speed_m_s, (int, float)) and math.isfinite(speed_m_s)
            and (speed_m_s == 0 or 0.1 <= speed_m_s <= 3.0)):
        raise ValueError(f'speed_m_s must be 0 (the paper\'s formulation) or 0.1..3.0 m/s, '
                         f'got {speed_m_s!r}')
    if speed_m_s == 0:
        return replace(options, sequence=sequence, speed_matched=False, objective='effort'), None
    return replace(options, sequence=sequence, speed_matched=True,
                   objective='effort-per-distance'), float(speed_m_s)


@dataclass
class JobState:
    job: SolveJob
    done: threading.Event = field(default_factory=threading.Event)
    outcome: tuple | None = None
    feedback: list = field(default_factory=list)    # (iteration, cost, infeasibility)


def toe_for(model: str, toe: str) -> str:
    """The toe model a request uses (the 7-link walker has no toe joint: actuated)."""
    if toe not in TOE_MODELS:
        raise ValueError(f'unknown toe model {toe!r}; expected one of {TOE_MODELS}')
    return 'actuated' if model == '7link' else toe


def validate(req: Request) -> None:
    if req.model not in MODELS:
        raise ValueError(f'unknown model {req.model!r}; expected one of {MODELS}')
    Anthropometry.from_subject(req.height_m, req.mass_kg, req.model)   # range checks
    n = req.options.nodes_per_domain
    if n < 3 or n % 2 == 0 or n > 51:
        raise ValueError(f'nodes_per_domain must be odd, 3..51 (got {n})')


def checked_damping(value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value) or value < 0:
        raise ValueError(f'damping_nm_s_per_rad must be a finite number >= 0, got {value!r}')
    return float(value)
