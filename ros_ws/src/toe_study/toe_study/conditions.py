"""The study's toe-stiffness conditions: labels, display values and SI stiffness.

The experiment (paper, "Toe joint stiffness selection") tested five conditions, named here by
their Nm/deg display value: ``0``, ``0.56``, ``0.98``, ``1.4`` and ``inf`` (rigid toe).
Interfaces carry stiffness in N*m/rad; Nm/deg is for people only.
"""
from __future__ import annotations

import math
import re

#: Canonical condition labels, in increasing stiffness.
CONDITIONS: tuple[str, ...] = ('0', '0.56', '0.98', '1.4', 'inf')

NM_PER_DEG_TO_NM_PER_RAD = 180.0 / math.pi


def nm_per_deg(label: str) -> float:
    """Display stiffness of a condition [Nm/deg]; ``inf`` for the rigid toe."""
    return float(canonical(label))


def nm_per_rad(label: str) -> float:
    """Stiffness of a condition in SI units [N*m/rad]."""
    return nm_per_deg(label) * NM_PER_DEG_TO_NM_PER_RAD


def display(label: str) -> str:
    """Human label, e.g. ``'0.98 Nm/deg'`` or ``'∞ Nm/deg'``."""
    c = canonical(label)
    return ('∞' if c == 'inf' else c) + ' Nm/deg'


_LABEL_RE = re.compile(r'^\s*(inf|∞|infinite|[0-9]*\.?[0-9]+)\s*(nm/deg)?\s*$', re.IGNORECASE)


def canonical(label: str) -> str:
    """Map a spelling such as ``'0.56Nm/deg'``, ``'inf Nm/deg'`` or ``0.98`` to its label.

    Raises ``ValueError`` for anything that is not one of the five study conditions.
    """
    m = _LABEL_RE.match(str(label))
    if not m:
        raise ValueError(f'unknown stiffness condition {label!r}; expected one of {CONDITIONS}')
    value = m.group(1).lower()
    if value in ('inf', '∞', 'infinite'):
        return 'inf'
    v = float(value)
    for c in CONDITIONS[:-1]:
        if abs(float(c) - v) < 1e-9:
            return c
    raise ValueError(f'unknown stiffness condition {label!r}; expected one of {CONDITIONS}')
