"""The model study's optimum at one condition, to start a probe from: the study's measured
speed there and the variant's converged, verified solution of one contact sequence, solved as
``model_study --sequences SEQUENCE`` solves it (all five conditions, its solves cache makes
that instant after such a run) or loaded from a solution file. Units: m/s, s."""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

from ..collocation.options import SolveOptions
from ..model.anthropometry import Anthropometry
from ..model.gait_domains import sequences_for
from ..model.walker import Walker
from ..solutions.gait_metrics import gait_metrics
from ..solutions.solution import StepSolution
from .model_study import CONDITIONS, active_bounds, run_variant
from .study_cache import StudyCache
from .variants import Variant, variant_named


@dataclass(frozen=True)
class StudyOptimum:
    variant: Variant             # restricted to the one sequence
    speed_m_s: float             # the study's Total mean speed at the condition
    means: dict                  # the study's Total means (toe_study.model_comparison)
    seed: StepSolution           # the variant's optimum there


def study_optimum(study_dir: str, params: Anthropometry, variant: str, sequence: str,
                  condition: str, options: SolveOptions, log: Callable[[str], None],
                  cache: StudyCache | None, seed_file: str | None = None) -> StudyOptimum:
    """ValueError for an unknown or unmatched variant or sequence, or no verified optimum."""
    from toe_study.model_comparison import group_means
    from toe_study.study_data import load_study
    if sequence not in sequences_for(params.model):
        raise ValueError(f'--sequence: unknown {sequence!r}; use '
                         f'{", ".join(sequences_for(params.model))}')
    v = variant_named(variant)
    if not v.speed_matched:
        raise ValueError(f'--variant {v.name}: not speed-matched')
    v = replace(v, sequences=(sequence,))
    means = group_means(load_study(study_dir))['Total']
    speed = float(means['speed_m_s'][CONDITIONS.index(condition)])
    if seed_file:
        seed = StepSolution.load(seed_file)
        if seed.sequence != sequence:
            raise ValueError(f'--seed walks {seed.sequence}, not {sequence}')
    else:
        solved: dict = {}
        speeds = dict(zip(CONDITIONS, (float(x) for x in means['speed_m_s'])))
        run_variant(params, v, speeds, options, log, CONDITIONS, solved=solved, cache=cache)
        seed = (solved.get(condition) or {}).get(sequence)
        if seed is None:
            raise ValueError(f'no converged, verified {variant} optimum at {condition} Nm/deg '
                             'to start from')
    return StudyOptimum(v, speed, means, seed)


def gait_row(sol: StepSolution) -> dict:
    """What a probe reports of one solve: cost, status, active bounds, the gait's timing and
    size [s, m, m/s], domain durations [s]."""
    walker = Walker(sol.params)
    m = gait_metrics(sol, walker)
    return {'double_support_s': sol.double_support_s, 'cost': float(sol.stats['cost']),
            'converged': bool(sol.stats['success']), 'verified': bool(sol.verified),
            'iterations': int(sol.stats['iterations']),
            'solve_time_s': float(sol.stats['solve_time_s']),
            'active_bounds': active_bounds(sol, walker),
            'stance_time_s': m['stance_time_s'],
            'stance_pct_gait_cycle': m['stance_pct_gait_cycle'],
            'step_time_s': sol.step_time_s, 'step_length_m': m['step_length_m'],
            'speed_m_s': m['speed_m_s'],
            'domain_points': [int(n) for n in (sol.options.get('domain_points') or ())],
            'domain_durations_s': [float(t) for t in sol.traj.durations]}
