"""The swinging foot's clearance of the floor (``SolveOptions.swing_clearance_rule``): what
keeps the effort optimum from dragging the toe along the floor after toe-off and gliding
the heel along it before heel strike. Heights [m] above the floor (z up), times [s].

- ``'points'``: every contact point of the swinging foot at least ``c`` (1 cm) up at the
  first domain's collocation points from its third on, and not at its last when that
  domain ends on the foot's strike. Where those points lie in time is the mesh's choice: on
  M points the foot must be ``c`` up ``T / K`` after toe-off (K = (M - 1) / 2 intervals)
  and come down from ``c`` within ``T / (M - 1)`` before its strike. A finer mesh therefore
  asks for a faster lift and a harder landing (1 cm in 35 ms on 11 points of a 0.35 s
  swing, 16 ms on 33 points of 0.5 s, 8 ms on 65): the constraint is not the same problem
  on two meshes. The rule of every result before 2026-12-24.
- ``'envelope'``: the same points at or above ``c 4 s (1 - s)`` at every collocation point
  of the swing, ``s`` the fraction of the swing's time from toe-off (0) to the foot's
  strike (1), the swing spanning every domain in which that foot has no contact: 1 cm at
  mid-swing, falling as a parabola to zero at both ends. ``s`` follows the domain
  durations (decision variables), so the envelope's times are the gait's, not the mesh's,
  and a finer mesh imposes it at more points of the same curve.
"""
from __future__ import annotations

from ..model.walker import CONTACT_POINTS, SIDES

RULES = ('points', 'envelope')


def check_rule(rule: str) -> None:
    """ValueError for an unknown rule."""
    if rule not in RULES:
        raise ValueError(f'swing_clearance_rule {rule!r}: one of {", ".join(RULES)}')


def swing_sides(domain) -> list[str]:
    """The sides with no contact in ``domain``."""
    return [sd for sd in SIDES if all(c.side != sd for c in domain.contacts)]


def swing_domains(domains) -> tuple[list[str], list[int]]:
    """(the sides swinging at the step's start, the indices of the domains of that swing:
    from the first until the domain in which one of those feet has a contact again)."""
    swing = swing_sides(domains[0])
    ds = []
    for d, dom in enumerate(domains):
        if any(c.side in swing for c in dom.contacts):
            break
        ds.append(d)
    return swing, ds


def _height(sw, side: str, point: str, V: dict, j: int, S):
    return sw.contact(side, point)(V['q'][:, j], V['dq'][:, j], S)[0][1]


def points_heights(sw, domain, V: dict, S, M: int) -> list:
    """The heights the ``'points'`` rule holds at or above ``c`` (MX) in the first domain
    ``domain`` with its variables ``V`` on ``M`` points (subject ``S``)."""
    swing = swing_sides(domain)
    # a domain that ends on the swing foot's strike: not at its last point
    last = M - 1 if any(sd in swing for sd, _ in domain.new_contacts) else M
    return [_height(sw, sd, pt, V, j, S)
            for sd in swing for pt in CONTACT_POINTS for j in range(2, last)]


def envelope_rows(sw, domains, variables, S, c: float, points) -> list:
    """The ``'envelope'`` rule's constraints (MX, each >= 0) over the swing of the feet free
    at the step's start, ``variables`` per domain dicts with 'q', 'dq' [nq x M] and the
    duration 'T', ``points`` the points per domain."""
    swing, ds = swing_domains(domains)
    if not swing or not ds:
        return []
    total = sum(variables[d]['T'] for d in ds)
    rows, start = [], 0
    for n, d in enumerate(ds):
        M, V = int(points[d]), variables[d]
        # point 0 of a later domain is the last point of the one before (continuity), and
        # the swing's first and last points have a zero envelope (the floor's own bound)
        j_last = M - 1 if n == len(ds) - 1 else M
        for j in range(1, j_last):
            s = (start + V['T'] * j / (M - 1)) / total
            env = 4.0 * c * s * (1 - s)
            rows += [_height(sw, sd, pt, V, j, S) - env for sd in swing for pt in CONTACT_POINTS]
        start = start + V['T']
    return rows
