"""Gait-event detection from force plates and markers (offline, zero-phase). ROS-free.

- Force plates: :mod:`.plates` (hysteresis thresholds on the vertical force).
- Markers, stances: located by Zeni's method (:mod:`.zeni`).
- Markers, event times (:mod:`.kinematic`): heel strike, heel-off and toe-off come from
  the heel and toe heights over their contact level (foot-velocity family,
  :mod:`.height_fits`), with levels learnt per trial (:mod:`.thresholds`); foot-flat, heel
  rise and toe-joint-off inside the stance from :mod:`.stance_phases`.

Times are in the recording's clock [s]. Events carry the source and a confidence in [0, 1].
"""
from __future__ import annotations

import warnings as pywarnings
from dataclasses import replace

import numpy as np

from ..gait_event import GaitEvent, sort_events
from ..io.lab_data import MarkerData, PlateData
from ..io.marker_sets import MarkerSetError, recognise
from .config import SIDE_PREFIX, DetectionConfig, parse_plate_sides
from .forked import Beside
from .kinematic import kinematic_events
from .plates import plate_contacts, plate_events
from .thresholds import learn_thresholds
from .zeni import zeni_events

__all__ = ['DetectionConfig', 'detect_events', 'foot_events', 'kinematic_events',
           'match_events', 'parse_plate_sides', 'plate_contacts', 'learn_thresholds',
           'zeni_events']


def _stances(events: list[GaitEvent], side: str, source: str) -> list[tuple[float, float]]:
    """(heel strike, toe-off) of each stance; a stance cut by the recording's start or end
    has NaN for the end it lacks (a leading toe-off, a trailing heel strike)."""
    ev = sort_events(e for e in events if e.side == side and e.source == source
                     and e.type in ('heel_strike', 'toe_off'))
    out = []
    if ev and ev[0].type == 'toe_off':
        out.append((float('nan'), ev[0].time_s))
    for a, b in zip(ev, ev[1:]):
        if a.type == 'heel_strike' and b.type == 'toe_off':
            out.append((a.time_s, b.time_s))
    if ev and ev[-1].type == 'heel_strike':
        out.append((ev[-1].time_s, float('nan')))
    return out


PARALLEL_MIN_FRAMES = 12000     # a recording this long (2 min at 100 Hz) is worth a fork


def detect_events(markers: MarkerData | None, plates: list[PlateData],
                  cfg: DetectionConfig | None = None,
                  workers: int = 1) -> tuple[list[GaitEvent], list[str]]:
    """All events of a recording and the warnings met on the way.

    Force-plate events where a plate saw the foot; marker events for every stance found by
    the Zeni method (which only locates the stances here: the event times come from the
    heel and toe heights, see :func:`kinematic_events`).

    ``workers`` 2: for a recording of ``PARALLEL_MIN_FRAMES`` marker frames or more, the
    first half of the plates' and the left foot's events are found in a forked child
    (:mod:`.forked`) while this process does the other plates and the right foot. The same
    events and warnings either way.
    """
    cfg = cfg or DetectionConfig()
    warnings: list[str] = []
    events: list[GaitEvent] = []
    names = {}
    if markers is not None:
        try:
            markers, cfg, names = _chosen_markers(markers, cfg, warnings)
        except MarkerSetError as exc:
            warnings.append(f'no marker events and no marker side assignment: {exc}')
            markers = None
    if markers is not None and workers > 1 and len(markers.t) >= PARALLEL_MIN_FRAMES:
        half = (len(plates) + 1) // 2
        beside = Beside(_share, plates[:half], markers, cfg, 'left')
        try:
            mine = _share(plates[half:], markers, cfg, 'right')  # (the child's meanwhile)
        except BaseException:
            beside.cancel()
            raise
        theirs = beside.result()
        parts = theirs[:-1] + mine[:-1] + [theirs[-1], mine[-1]]     # the serial order
    else:
        parts = _share(plates, markers, cfg, 'left')
        if markers is not None:
            parts.append(foot_events(markers, 'right', cfg))
    for ev, w in parts:
        events += ev
        warnings += w
    # internal marker names back to the recording's (a new record: cheaper than replace())
    events = [GaitEvent(e.time_s, e.side, e.type, e.source, e.confidence, names[e.source_id])
              if e.source_id in names else e for e in events]
    return sort_events(events), warnings


def _share(plates: list[PlateData], markers: MarkerData | None, cfg: DetectionConfig,
           side: str) -> list[tuple[list[GaitEvent], list[str]]]:
    """(events, warnings) of each plate, then of one foot's markers (if any)."""
    out = []
    for plate in plates:
        w: list[str] = []
        out.append((plate_events(plate, markers, cfg, w), w))
    if markers is not None:
        out.append(foot_events(markers, side, cfg))
    return out


def _chosen_markers(markers: MarkerData, cfg: DetectionConfig, warnings: list[str]):
    """The recording's chosen heel, toe, metatarsal-head and pelvis markers alone, under fixed
    internal names (the detectors' names), the config naming them, and internal ->
    recording names. The choice is reported in ``warnings`` as a 'markers (...)' line."""
    choice = recognise(markers.names, cfg.heel, cfg.toe, cfg.pelvis)
    warnings.append(choice.describe())
    if choice.missing_mtp():
        warnings.append(choice.missing_mtp())
    extra, cols, back = [], [], {}
    for side, p in SIDE_PREFIX.items():
        roles = [('heel', choice.heel[side]), ('toe', choice.toe[side])]
        if side in choice.mtp:
            roles.append(('mtp', choice.mtp[side]))
        for role, name in roles:
            extra.append(f'{p}{_INTERNAL[role]}')
            cols.append(markers.marker(name))
            back[extra[-1]] = name
    with pywarnings.catch_warnings():
        pywarnings.simplefilter('ignore', RuntimeWarning)          # all-NaN frames
        cols.append(np.nanmean(np.stack([markers.marker(n) for n in choice.pelvis]), axis=0))
    extra.append(_INTERNAL['pelvis'])
    # the detectors read these markers only: the rest of a full marker set is not copied
    m = MarkerData(markers.t, markers.frame, extra, np.stack(cols, axis=1))
    return m, replace(cfg, heel=_INTERNAL['heel'], toe=_INTERNAL['toe'],
                      mtp=_INTERNAL['mtp'], pelvis=(_INTERNAL['pelvis'],)), back


_INTERNAL = {'heel': '__heel__', 'toe': '__toe__', 'mtp': '__mtp__', 'pelvis': '__pelvis__'}


def foot_events(markers: MarkerData, side: str,
                cfg: DetectionConfig) -> tuple[list[GaitEvent], list[str]]:
    """Marker events of one foot and their warnings: stances located by Zeni, times from
    the heights."""
    warnings: list[str] = []
    coarse = _stances(zeni_events(markers, side, cfg, warnings), side, 'markers')
    return kinematic_events(markers, side, coarse, cfg, warnings), warnings


def match_events(reference: list[GaitEvent], test: list[GaitEvent],
                 tolerance_s: float) -> tuple[int, int, list[float]]:
    """For each reference event, the nearest test event of the same side and type.
    Returns (n_reference, n_within_tolerance, signed errors test - reference [s])."""
    errors, hits = [], 0
    for r in reference:
        cands = [e.time_s - r.time_s for e in test if e.side == r.side and e.type == r.type]
        if not cands:
            continue
        err = min(cands, key=abs)
        if abs(err) <= 0.5:                       # beyond half a second: a different event
            errors.append(err)
            hits += abs(err) <= tolerance_s
    return len(reference), hits, errors
