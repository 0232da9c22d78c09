"""The contact sequence of one step (left toe-off to right toe-off), per model (paper Fig. 2).

Each domain lists its active contact constraints as (side, point, axes): ``'xz'`` holds the
point fixed on the ground, ``'z'`` only keeps it on the ground. The sets are chosen so that
the constraints are independent: a flat rigid foot is held by its heel (x, z) and a second
point (z) only, never by two full point constraints (that would repeat the horizontal one).
``event`` is the event that ends the domain; ``impact`` marks events that create contact.
Events that happen at one instant are joined by ``+`` (``RHO+LHS``: the heel rises as the
other heel strikes), in the event and in the domain names.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..event_codes import closing_events


@dataclass(frozen=True)
class Constraint:
    side: str       # 'r' / 'l'
    point: str      # 'heel' / 'mtp' / 'toe'
    axes: str       # 'xz' or 'z'


@dataclass(frozen=True)
class Domain:
    name: str                        # e.g. 'LTO_RHO'
    contacts: tuple[Constraint, ...]
    event: str                       # event closing the domain, e.g. 'RHO'
    impact: bool                     # True if the closing event creates contact
    new_contacts: tuple[tuple[str, str], ...] = ()   # (side, point) touching down at event

    @property
    def events(self) -> tuple[str, ...]:
        """The events closing the domain, e.g. ('RHO', 'LHS') for 'RHO+LHS'."""
        return tuple(self.event.split('+'))

    @property
    def n_constraints(self) -> int:
        return sum(len(c.axes) for c in self.contacts)

    @property
    def force_rows(self) -> tuple[tuple[str, str, str], ...]:
        """(side, point, axis) of every contact force row, in the order of the force vector:
        for an ``'xz'`` constraint the horizontal (x) row, then the vertical (z) one. Forces are
        world-frame components [N] of the ground's force on the point."""
        return tuple((c.side, c.point, a) for c in self.contacts for a in c.axes)

    @property
    def double_support(self) -> bool:
        """Both feet on the ground in this domain."""
        return {c.side for c in self.contacts} == {'r', 'l'}

    def flat_feet(self) -> set[str]:
        """Sides whose heel, toe joint and toe tip are all held (foot and toe flat)."""
        return {s for s in ('r', 'l')
                if {'heel', 'mtp', 'toe'} <= {c.point for c in self.contacts if c.side == s}}

    def force_layout(self) -> dict[str, dict[str, list[int]]]:
        """Per side ('r', 'l'): indices into :attr:`force_rows` of the horizontal ('x') and
        the normal ('z') force components."""
        lay = {s: {'x': [], 'z': []} for s in ('r', 'l')}
        for k, (side, _, axis) in enumerate(self.force_rows):
            lay[side][axis].append(k)
        return lay


def _c(spec: str) -> tuple[Constraint, ...]:
    out = []
    for tok in spec.split():
        side_point, axes = tok.split(':')
        side, point = side_point.split('.')
        out.append(Constraint(side, point, axes))
    return tuple(out)


SEVEN_LINK: tuple[Domain, ...] = (
    Domain('LTO_RHO', _c('r.heel:xz r.toe:z'), 'RHO', False),
    Domain('RHO_LHS', _c('r.toe:xz'), 'LHS', True, (('l', 'heel'),)),
    Domain('LHS_LTS', _c('r.toe:xz l.heel:xz'), 'LTS', True, (('l', 'toe'),)),
    Domain('LTS_RTO', _c('r.toe:xz l.heel:xz l.toe:z'), 'RTO', False),
)

NINE_LINK: tuple[Domain, ...] = (
    Domain('LTO_RHO', _c('r.heel:xz r.mtp:z r.toe:z'), 'RHO', False),
    Domain('RHO_LHS', _c('r.mtp:xz r.toe:z'), 'LHS', True, (('l', 'heel'),)),
    Domain('LHS_LTS', _c('r.mtp:xz r.toe:z l.heel:xz'), 'LTS', True,
           (('l', 'mtp'), ('l', 'toe'))),
    Domain('LTS_RTJO', _c('r.mtp:xz r.toe:z l.heel:xz l.mtp:z l.toe:z'), 'RTJO', False),
    Domain('RTJO_RTO', _c('r.toe:xz l.heel:xz l.mtp:z l.toe:z'), 'RTO', False),
)

# The stance heel rises after the other foot's heel strike (the study's subjects: heel-off at
# 51-57 % of the gait cycle, contralateral heel strike near 50 %), before its foot is flat.
NINE_LINK_HO_AFTER_LHS: tuple[Domain, ...] = (
    Domain('LTO_LHS', _c('r.heel:xz r.mtp:z r.toe:z'), 'LHS', True, (('l', 'heel'),)),
    Domain('LHS_RHO', _c('r.heel:xz r.mtp:z r.toe:z l.heel:xz'), 'RHO', False),
    Domain('RHO_LTS', _c('r.mtp:xz r.toe:z l.heel:xz'), 'LTS', True,
           (('l', 'mtp'), ('l', 'toe'))),
    NINE_LINK[3],
    NINE_LINK[4],
)

# ... or only once the other foot is flat: a phase of two flat feet.
NINE_LINK_HO_AFTER_LTS: tuple[Domain, ...] = (
    NINE_LINK_HO_AFTER_LHS[0],
    Domain('LHS_LTS', _c('r.heel:xz r.mtp:z r.toe:z l.heel:xz'), 'LTS', True,
           (('l', 'mtp'), ('l', 'toe'))),
    Domain('LTS_RHO', _c('r.heel:xz r.mtp:z r.toe:z l.heel:xz l.mtp:z l.toe:z'), 'RHO', False),
    Domain('RHO_RTJO', _c('r.mtp:xz r.toe:z l.heel:xz l.mtp:z l.toe:z'), 'RTJO', False),
    NINE_LINK[4],
)

# The stance foot comes down flat only after the other foot's toe-off (the shared real trial:
# the contralateral foot-flat follows toe-joint-off and toe-off): the step opens on the heel
# alone, and the MTP leaves the ground after the other heel strike, as in the paper's order.
NINE_LINK_TS_AFTER_TO: tuple[Domain, ...] = (
    Domain('LTO_RTS', _c('r.heel:xz'), 'RTS', True, (('r', 'mtp'), ('r', 'toe'))),
    Domain('RTS_RHO', _c('r.heel:xz r.mtp:z r.toe:z'), 'RHO', False),
    NINE_LINK[1],
    Domain('LHS_RTJO', _c('r.mtp:xz r.toe:z l.heel:xz'), 'RTJO', False),
    Domain('RTJO_RTO', _c('r.toe:xz l.heel:xz'), 'RTO', False),
)

# The paper's order with the events the optimum brings together joined: every verified
# paper-order optimum ends RHO->LHS and LTS->RTJO on their minimum duration (the heel stays
# down until the other heel strikes, the toe joint until the other toe strikes), so here the
# heel rises at the other heel strike and the toe joint at the other toe strike, and neither
# domain is squeezed to a bound. At each impact the released point carries no impulse.
NINE_LINK_COINCIDENT: tuple[Domain, ...] = (
    Domain('LTO_RHO+LHS', NINE_LINK[0].contacts, 'RHO+LHS', True, (('l', 'heel'),)),
    Domain('RHO+LHS_LTS+RTJO', NINE_LINK[2].contacts, 'LTS+RTJO', True,
           (('l', 'mtp'), ('l', 'toe'))),
    Domain('LTS+RTJO_RTO', NINE_LINK[4].contacts, 'RTO', False),
)

# model -> sequence name -> domains; 'paper' is the study's order (paper Fig. 2)
SEQUENCES: dict[str, dict[str, tuple[Domain, ...]]] = {
    '7link': {'paper': SEVEN_LINK},
    '9link': {'paper': NINE_LINK, 'ho-after-lhs': NINE_LINK_HO_AFTER_LHS,
              'ho-after-lts': NINE_LINK_HO_AFTER_LTS, 'ts-after-to': NINE_LINK_TS_AFTER_TO,
              'coincident': NINE_LINK_COINCIDENT},
}


def sequences_for(model: str) -> tuple[str, ...]:
    """Names of the admissible contact sequences of ``model``, the paper's first."""
    if model not in SEQUENCES:
        raise ValueError(f'unknown model {model!r}')
    return tuple(SEQUENCES[model])


def domains_for(model: str, sequence: str = 'paper',
                locked: bool = False) -> tuple[Domain, ...]:
    """The domains of one step of ``model`` in contact sequence ``sequence``; ``locked``:
    the 9-link walker with its toe joints held at 0 (:func:`locked_toe`)."""
    if model not in SEQUENCES:
        raise ValueError(f'unknown model {model!r}')
    try:
        doms = SEQUENCES[model][sequence]
        return locked_toe(doms) if locked and model == '9link' else doms
    except KeyError:
        raise ValueError(f'{model}: unknown contact sequence {sequence!r} (known: '
                         f'{", ".join(SEQUENCES[model])})') from None


def locked_toe(domains: tuple[Domain, ...]) -> tuple[Domain, ...]:
    """The domains for toe joints held at 0 (names kept, contacts changed). With the toe
    locked, heel, MTP and toe tip are collinear on one rigid body: a flat foot drops its MTP
    row (it would repeat heel and toe tip), and a foot on MTP and toe tip without its heel
    stands on the toe tip alone (``toe:xz``): it cannot keep MTP and tip down with the heel
    up, so its heel-off is where it rolls onto the tip and toe-joint-off changes nothing."""
    out = []
    for d in domains:
        keep = []
        for c in d.contacts:
            pts = {x.point for x in d.contacts if x.side == c.side}
            if c.point == 'mtp':
                continue
            if c.point == 'toe' and 'mtp' in pts and 'heel' not in pts:
                c = Constraint(c.side, 'toe', 'xz')
            keep.append(c)
        held_heel = {c.side for c in d.contacts if c.point == 'heel'}
        new = tuple((s, pt) for s, pt in d.new_contacts
                    if not (pt == 'mtp' and s in held_heel))
        out.append(Domain(d.name, tuple(keep), d.event, d.impact, new))
    return tuple(out)


def sequence_named(model: str, domain_names) -> str:
    """The name of the sequence whose domains are ``domain_names``; ValueError if none."""
    names = list(domain_names)
    for seq, doms in SEQUENCES.get(model, {}).items():
        if [d.name for d in doms] == names:
            return seq
    raise ValueError(f'{model}: no contact sequence has the domains {names}')


def event_order(domains) -> list[str]:
    """The events of a step in order, e.g. ['RHO', 'LHS', 'LTS', 'RTJO', 'RTO']; events
    at one instant in their written order."""
    return [e for d in domains for e in d.events]


def closing_index(domain_names, event: str) -> int:
    """Index of the domain that ``event`` (e.g. 'RHO') closes; ValueError if none does."""
    for i, name in enumerate(domain_names):
        if event in closing_events(name):
            return i
    raise ValueError(f'no domain of {list(domain_names)} ends with {event}')
