"""Which gait event opens which domain of a step: the codes in the domain names.

A domain is named by the events that open and close it (``RHO_LHS``: right heel-off to left
heel strike). The step is periodic under the leg swap, so an event of either foot opens the
same domain: ``RHO`` and its mirror ``LHO`` both open ``RHO_LHS``. Events joined by ``+``
happen at one instant in the model; on a person one comes first, and either opens the domain
(``RHO+LHS_LTS+RTJO`` opens at the heel-off or at the other heel strike, whichever is news).
"""
from __future__ import annotations

# toe_msgs/GaitEvent.type codes -> the event suffix used in the domain names
EVENT_TYPE_CODES = {0: 'HS', 1: 'TS', 2: 'HO', 3: 'TO', 4: 'TS', 5: 'TJO'}
EVENT_WORDS = {'heel_strike': 'HS', 'foot_flat': 'TS', 'toe_strike': 'TS', 'heel_off': 'HO',
               'toe_off': 'TO', 'toe_joint_off': 'TJO'}
SIDE_LETTER = {'left': 'L', 'right': 'R'}


def opening_events(domain_name: str) -> tuple[str, ...]:
    """The events that open the domain named ``domain_name``: 'RHO+LHS_LTS+RTJO' ->
    ('RHO', 'LHS')."""
    return tuple(domain_name.split('_')[0].split('+'))


def closing_events(domain_name: str) -> tuple[str, ...]:
    """The events that close the domain named ``domain_name``: 'RHO+LHS_LTS+RTJO' ->
    ('LTS', 'RTJO')."""
    return tuple(domain_name.split('_')[-1].split('+'))


def opening_codes(domain_names) -> dict[str, int]:
    """Event code (both sides) -> index of the domain it opens. ValueError for a name whose
    first code is not a side letter and an event."""
    out = {}
    for i, name in enumerate(domain_names):
        for opening in opening_events(name):                # e.g. 'LTO'; 'RHO+LHS': both
            if len(opening) < 2 or opening[0] not in 'LR':
                raise ValueError(f'domain {name!r}: no opening event code')
            mirror = {'L': 'R', 'R': 'L'}[opening[0]] + opening[1:]
            out[opening] = out[mirror] = i
    return out


LATE_WINDOW_S = 2.0          # an event this much older than the latest one is a new clock


class EventClock:
    """Which arriving gait events are news. Detectors decide some events later than others
    (a foot-flat after its plateau window, a plate toe-off after its flight time, a lagging
    node), so events can arrive out of time order: one stamped before the latest event acted
    on, and less than ``window_s`` before it, is late and must not move the domain back.
    One stamped earlier still is a restarted clock (a replay begun again) and is news."""

    def __init__(self, window_s: float = LATE_WINDOW_S):
        self.window_s = window_s
        self.latest: float | None = None

    def fresh(self, t: float) -> bool:
        """Whether an event stamped ``t`` [s] is news; if so it becomes the latest."""
        if self.latest is not None and self.latest - self.window_s < t < self.latest:
            return False
        self.latest = t
        return True


def domain_walk(domain_names, events) -> list[tuple[float, str]]:
    """The domains a walker passes through, in the order of ``events`` ((time [s], side
    'left'/'right', type word as in EVENT_WORDS) each, as they arrive): (entry time, domain
    name) for every event that is news (:class:`EventClock`) and opens a domain other than
    the current one. Events that open no domain of this sequence are skipped."""
    opens = opening_codes(domain_names)
    clock = EventClock()
    out: list[tuple[float, str]] = []
    for t, side, kind in events:
        code = SIDE_LETTER.get(side, '') + EVENT_WORDS.get(kind, '')
        if code in opens and clock.fresh(float(t)):
            name = domain_names[opens[code]]
            if not out or out[-1][1] != name:
                out.append((float(t), name))
    return out


def full_steps(walk: list[tuple[float, str]], first: str) -> list[list[tuple[float, str]]]:
    """The walk cut at each entry into domain ``first``: every step that starts there and
    ends with the next entry into it (the walk's first and last pieces are partial)."""
    starts = [i for i, (_, name) in enumerate(walk) if name == first]
    return [walk[a:b] for a, b in zip(starts, starts[1:])]
