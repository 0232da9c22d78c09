"""The model study's formulation variants: each a named objective and gait with its physical
reason, written before any of its results (README, Variants)."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Variant:
    name: str
    reason: str
    objective: str                       # transcription.OBJECTIVES
    speed_matched: bool
    sequences: tuple[str, ...] | None    # None: every admissible sequence
    work_weight: float = 0.0
    negative_work_ratio: float = 0.0
    torque_rate_time_s: float = 0.0
    effort_norm: str = 'squared'


VARIANTS: tuple[Variant, ...] = (
    Variant('paper', "the paper's formulation, for reproduction: effort (sum of squared joint "
            "torques) per step, step time <= 0.7 s, COM travel >= 0.6 m, the paper's "
            "contact sequence", 'effort', False, ('paper',)),
    Variant('speed-effort', 'people walking at a given speed pick the step length and '
            'cadence that cost least per metre: the same effort per metre of travel at the '
            "measured speed, step time and length free, the cheapest contact sequence",
            'effort-per-distance', True, None),
    Variant('speed-effort-work', 'muscle pays mainly for positive work (about 25 % '
            'efficiency), which squared torques undercount at push-off: effort plus positive '
            'joint work per metre, at the measured speed, the cheapest sequence',
            'effort+work-per-distance', True, None, work_weight=10.0),
    Variant('speed-metabolic', 'muscle also spends energy braking (negative work costs about '
            'a fifth of positive work per joule: efficiencies +25 % and -120 %); charged only '
            'for pushing, the two legs can push against each other in double support for '
            'free: effort plus positive and 0.21 x negative joint work per metre, at the '
            'measured speed, the cheapest sequence',
            'effort+work-per-distance', True, None, work_weight=10.0,
            negative_work_ratio=0.21),
    Variant('speed-excitation', 'muscle torque is made through activation dynamics '
            '(time constants about 15 ms rising and 50 ms falling), so the drive is '
            'u + tau du/dt and a torque cannot jump: the effort of that drive, sum u^2 + '
            'tau^2 (du/dt)^2 with tau = 0.03 s and the torques continuous, per metre at the '
            'measured speed, the cheapest sequence. It charges the fast torque swings that '
            'whip light segments, the job the 300 rad/s^2 mesh bound does without a physical '
            'reason',
            'effort-per-distance', True, None, torque_rate_time_s=0.03),
    Variant('speed-force-time', "a muscle's metabolic rate while it holds a force grows "
            'about in proportion to the force (the cost of generating force), not with its '
            'square. Squared torques make an impulse cheaper the longer it is spread (the '
            'same impulse over twice the time costs half), and the trailing ankle pushes off '
            'through the whole double support: effort sum |u| dt per metre at the measured '
            'speed, the cheapest sequence',
            'effort-per-distance', True, None, effort_norm='absolute'),
)


def variant_named(name: str) -> Variant:
    for v in VARIANTS:
        if v.name == name:
            return v
    raise ValueError(f'unknown variant {name!r} (known: {", ".join(v.name for v in VARIANTS)})')
