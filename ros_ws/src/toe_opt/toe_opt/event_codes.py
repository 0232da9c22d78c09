"""Which gait event opens which domain of a step: the codes in the domain names.

A domain is named by the events that open and close it (``RHO_LHS``: right heel-off to left
heel strike). The step is periodic under the leg swap, so an event of either foot opens the
same domain: ``RHO`` and its mirror ``LHO`` both open ``RHO_LHS``.
"""
from __future__ import annotations

# toe_msgs/GaitEvent.type codes -> the event suffix used in the domain names
EVENT_TYPE_CODES = {0: 'HS', 1: 'TS', 2: 'HO', 3: 'TO', 4: 'TS', 5: 'TJO'}
EVENT_WORDS = {'heel_strike': 'HS', 'foot_flat': 'TS', 'toe_strike': 'TS', 'heel_off': 'HO',
               'toe_off': 'TO', 'toe_joint_off': 'TJO'}
SIDE_LETTER = {'left': 'L', 'right': 'R'}


def opening_codes(domain_names) -> dict[str, int]:
    """Event code (both sides) -> index of the domain it opens. ValueError for a name whose
    first code is not a side letter and an event."""
    out = {}
    for i, name in enumerate(domain_names):
        opening = name.split('_')[0]                        # e.g. 'LTO'
        if len(opening) < 2 or opening[0] not in 'LR':
            raise ValueError(f'domain {name!r}: no opening event code')
        mirror = {'L': 'R', 'R': 'L'}[opening[0]] + opening[1:]
        out[opening] = out[mirror] = i
    return out
