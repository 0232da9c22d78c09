"""Which markers are the heels, toes and pelvis: recognised from common marker-set names.

Covers the OpenSim examples (gait2392: ``R.Heel``, ``R.Toe.Tip``, ``V.Sacral``; other labs'
``R.Toe``, ``R.MT5``, ``R.PSIS``, ``S2``), Plug-in Gait / Helen Hayes / CAST style names
(``RHEE``, ``RTOE``, ``LASI``, ``RPSI``, ``SACR``), underscore and word forms (``R_Heel``,
``RightHeel``) and labels with a subject prefix (``Subject:LHEE``). Matching ignores case.
The pelvis reference is the sacrum marker if there is one, else the mean of both PSIS, else
of both ASIS markers. :func:`recognise` says which names it chose; with explicit names
(``override``) only those are used, and anything missing is named in the error.
"""
from __future__ import annotations

from dataclasses import dataclass, field

SIDES = {'right': ('R', 'Right'), 'left': ('L', 'Left')}
# role -> name stems in order of preference; {S} is the side letter or word
HEEL = ('{S}.Heel', '{S}HEE', '{S}_HEE', '{S}.HEE', '{S}Heel', '{S}_Heel', '{S}CAL', '{S}_Calc',
        '{S}.Calc', '{S}HEEL')
TOE = ('{S}.Toe.Tip', '{S}.Toe', '{S}TOE', '{S}_TOE', '{S}.TOE', '{S}Toe', '{S}_Toe', '{S}TT',
       '{S}.Toe.Tip', '{S}MT2', '{S}.MT2', '{S}_MT2', '{S}MT1', '{S}.MT1', '{S}MT5', '{S}.MT5',
       '{S}_MT5', '{S}MH5', '{S}FM5')
# metatarsal heads (optional: foot-flat and toe-joint-off need one): the synthetic walker's
# MTP, OpenSim's toe markers beside the tip (R.Toe.Lat / R.Toe.Med sit on the 5th and 1st
# heads), Plug-in Gait / Oxford foot model / IOR names
MTP = ('{S}.MTP', '{S}MTP', '{S}_MTP', '{S}.Toe.Lat', '{S}.Toe.Med', '{S}MT5', '{S}.MT5',
       '{S}_MT5', '{S}MH5', '{S}FM5', '{S}VMH', '{S}MT1', '{S}.MT1', '{S}_MT1', '{S}MH1',
       '{S}FM1', '{S}P1M', '{S}MT2', '{S}.MT2', '{S}_MT2', '{S}FM2')
SACRUM = ('V.Sacral', 'SACR', 'S2', 'Sacrum', 'SACRUM', 'V_Sacral', 'Sacral', 'S1')
PSIS = ('{S}.PSIS', '{S}PSI', '{S}PSIS', '{S}_PSIS', '{S}.PSI')
ASIS = ('{S}.ASIS', '{S}ASI', '{S}ASIS', '{S}_ASIS', '{S}.ASI')


class MarkerSetError(ValueError):
    """The recording lacks markers the detector needs (the message names them)."""


@dataclass(frozen=True)
class MarkerChoice:
    """Marker names chosen per foot and the pelvis markers averaged."""

    heel: dict[str, str]          # side -> name as in the recording
    toe: dict[str, str]
    pelvis: tuple[str, ...]
    how: str                      # 'explicit' or 'recognised'
    mtp: dict[str, str] = field(default_factory=dict)   # side -> metatarsal-head marker

    def describe(self) -> str:
        feet = '; '.join(f'{s} heel {self.heel[s]}, toe {self.toe[s]}' +
                         (f', MTP {self.mtp[s]}' if s in self.mtp else ', no MTP marker')
                         for s in ('right', 'left') if s in self.heel)
        return f'markers ({self.how}): {feet}; pelvis mean of {", ".join(self.pelvis)}'

    def missing_mtp(self) -> str | None:
        """A message naming the feet without a metatarsal-head marker, or None."""
        sides = [s for s in ('right', 'left') if s not in self.mtp]
        if not sides:
            return None
        return (f'no metatarsal-head marker on the {" and ".join(sides)} foot (none of '
                f'{", ".join(st.replace("{S}", "R") for st in MTP[:6])}, ...): no foot-flat '
                'from it (the toe marker stands in) and no toe-joint-off; heel strike, '
                'heel-off and toe-off are still found')


def _bare(name: str) -> str:
    """Label without a subject prefix (``Subject:LHEE`` -> ``LHEE``), lower case."""
    return name.rsplit(':', 1)[-1].strip().lower()


def find_marker(names: list[str], stems, side: str | None = None) -> str | None:
    """The first of ``names`` matching one of ``stems`` (in order; ``{S}`` is the side's
    letter or word, subject prefixes and case ignored), or None."""
    index = {}
    for n in names:
        index.setdefault(_bare(n), n)
    for stem in stems:
        letters = SIDES[side] if side else ('',)
        for s in letters:
            hit = index.get(stem.replace('{S}', s).lower())
            if hit is not None:
                return hit
    return None


def recognise(names: list[str], heel: str | None = None, toe: str | None = None,
              pelvis: tuple[str, ...] | None = None) -> MarkerChoice:
    """The heel, toe and pelvis markers of a recording.

    ``heel`` / ``toe``: explicit names after the side prefix (``Heel`` for ``R.Heel``) or full
    names per side joined as ``RHEE,LHEE``; ``pelvis``: explicit pelvis marker names. A
    role not given explicitly is recognised. MarkerSetError names what is missing.
    """
    names = list(names)
    have = {_bare(n): n for n in names}
    how = 'explicit' if heel or toe or pelvis else 'recognised'
    choice_heel, choice_toe, missing = {}, {}, []
    for side, letters in SIDES.items():
        for role, explicit, stems, out in (('heel', heel, HEEL, choice_heel),
                                           ('toe', toe, TOE, choice_toe)):
            if explicit:
                cands = [f'{letters[0]}.{explicit}', f'{letters[0]}{explicit}', explicit]
                if ',' in explicit:
                    r, _, l_ = explicit.partition(',')
                    cands = [r.strip() if side == 'right' else l_.strip()]
                hit = next((have[c.lower()] for c in cands if c.lower() in have), None)
                if hit is None:
                    missing.append(f'{side} {role} {" or ".join(cands)}')
                    continue
            else:
                hit = find_marker(names, stems, side)
                if hit is None:
                    shown_stems = ', '.join(st.replace('{S}', letters[0]) for st in stems[:4])
                    missing.append(f'{side} {role} (none of {shown_stems}, ...)')
                    continue
            out[side] = hit
    if pelvis:
        pel = tuple(have.get(p.lower()) for p in pelvis)
        if None in pel:
            missing.append('pelvis ' + ', '.join(p for p, h in zip(pelvis, pel) if h is None))
    else:
        sac = find_marker(names, SACRUM)
        pel = (sac,) if sac else ()
        for group in (PSIS, ASIS):
            if pel:
                break
            pair = tuple(find_marker(names, group, s) for s in SIDES)
            if all(pair):
                pel = pair
        if not pel:
            missing.append('pelvis (a sacrum marker such as V.Sacral / SACR / S2, or both '
                           'PSIS or both ASIS markers)')
    if missing:
        shown = ', '.join(names[:30]) + (' ...' if len(names) > 30 else '')
        raise MarkerSetError('markers not found: ' + '; '.join(missing) +
                             f' (the recording has: {shown}; name them with the heel / toe / '
                             'pelvis options)')
    mtp = {}
    for side in SIDES:
        hit = find_marker([n for n in names if n != choice_toe[side]], MTP, side)
        if hit is not None:
            mtp[side] = hit
    return MarkerChoice(choice_heel, choice_toe, tuple(pel), how, mtp)
