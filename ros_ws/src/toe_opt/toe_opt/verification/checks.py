"""What a verification reports: acceptance limits, one check's figure, the verdict. SI units."""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np


@dataclass(frozen=True)
class Limits:
    """Acceptance limits (SI units)."""

    momentum_m_s: float = 0.01          # unexplained whole-body velocity per interval / impact
    # forward simulation vs solution: knot to knot, every interval
    shot_position_m: float = 0.001
    shot_velocity_m_s: float = 0.01
    # ... and every angular coordinate (the base pitch and each joint), which the COM cannot
    # show for a light segment. A gross-error limit: the 11-point meshes do not resolve the
    # swinging toe's release after toe-off (1.4-8.4 deg, <= 2.3 rad/s in every passive-toe
    # solution measured; the 33-point study meshes <= 0.74 deg), while a free toe (k = 0)
    # whips 84 deg / 44 rad/s away from its collocated path (scripts/coordinate_gap_survey.py)
    shot_angle_rad: float = 0.3
    shot_rate_rad_s: float = 10.0
    # ... and open-loop over whole domains whose fastest unstable mode grows at most
    # ``max_amplification``-fold over the domain (longer domains: reported, not judged)
    com_position_m: float = 0.01
    com_velocity_m_s: float = 0.05
    max_amplification: float = 10.0
    energy_fraction: float = 0.02       # energy residual / absolute actuator work
    penetration_m: float = 0.003        # free contact points below the ground between points
    held_drift_m: float = 0.003         # held contact points moving between points
    force_fraction: float = 0.02        # friction-cone / unilateral violation [body weights]
    samples_per_interval: int = 10
    friction: float = 0.8               # coefficient the solution was made with


@dataclass
class Check:
    name: str
    value: float
    limit: float
    unit: str
    where: str = ''

    @property
    def passed(self) -> bool:
        return bool(np.isfinite(self.value) and self.value <= self.limit)

    def line(self) -> str:
        mark = 'ok  ' if self.passed else 'FAIL'
        at = f'  (worst: {self.where})' if self.where else ''
        return f'  {mark} {self.name:<34} {self.value:10.4g} {self.unit:<6} limit {self.limit:g}{at}'


@dataclass
class Verification:
    checks: list[Check]
    details: dict = field(default_factory=dict)

    @property
    def verified(self) -> bool:
        return all(c.passed for c in self.checks)

    def check(self, name: str) -> Check:
        return next(c for c in self.checks if c.name == name)

    @classmethod
    def from_dict(cls, doc: dict) -> 'Verification':
        """Inverse of :meth:`to_dict` (e.g. the ``verification`` of a solution file)."""
        return cls([Check(c['name'], c['value'], c['limit'], c['unit'], c.get('where', ''))
                    for c in doc['checks']], doc.get('details', {}))

    def to_dict(self) -> dict:
        return {'verified': self.verified,
                'checks': [dict(asdict(c), passed=c.passed) for c in self.checks],
                'details': self.details}

    def report(self) -> str:
        head = 'verified' if self.verified else 'NOT verified'
        return '\n'.join([f'verification: {head}'] + [c.line() for c in self.checks])


def verification_note(doc: dict | None) -> tuple[bool, str]:
    """(verified, one line) of a :meth:`Verification.to_dict` document: 'verified', the failed
    checks, or 'never checked' for None."""
    if doc is None:
        return False, 'never checked'
    if doc['verified']:
        return True, 'verified'
    return False, 'NOT verified: ' + ', '.join(c['name'] for c in doc['checks'] if not c['passed'])
