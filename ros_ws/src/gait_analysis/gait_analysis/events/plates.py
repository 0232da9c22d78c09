"""Force-plate events: heel strike and toe-off of each contact, and which foot made it.
ROS-free; forces [N], times [s] in the plate's clock, positions [m] in the lab frame.

Contact while the vertical force exceeds ``contact_on_n`` (20 N), until it falls below
``contact_off_n`` (hysteresis); heel strike at the rise, toe-off at the fall, both
interpolated between samples. Each contact is given to the foot whose heel-toe midpoint is
nearest the centre of pressure (or to ``plate_sides``)."""
from __future__ import annotations

import warnings as pywarnings

import numpy as np

from ..gait_event import GaitEvent
from ..io.lab_data import MarkerData, PlateData
from .config import SIDE_PREFIX, DetectionConfig
from .signals import crossings, lowpass


def plate_contacts(plate: PlateData, cfg: DetectionConfig) -> list[tuple[float, float]]:
    """(t_on, t_off) of each contact on one plate (hysteresis thresholds); NaN for an end
    outside the recording (loaded at its start or end)."""
    fz = plate.force[:, 2]
    if cfg.force_cutoff_hz:
        fz = lowpass(fz, plate.rate_hz, cfg.force_cutoff_hz)
    ons = crossings(plate.t, fz, cfg.contact_on_n, True)
    offs = crossings(plate.t, fz, cfg.contact_off_n, False)
    out: list[list[float]] = []
    nxt = np.searchsorted(offs, ons, side='right')               # first fall after each rise
    for t_on, k in zip(ons, nxt):
        t_off = float(offs[k]) if k < len(offs) else float('nan')   # nan: loaded at the end
        if out and (t_on <= out[-1][1] or t_on - out[-1][1] < cfg.min_flight_s):
            out[-1][1] = t_off                                    # a dip, not a flight
            continue
        out.append([float(t_on), t_off])
    # a plate loaded from the start shows its first toe-off only
    if len(offs) and (not len(ons) or offs[0] < ons[0]):
        out.insert(0, [float('nan'), float(offs[0])])
    return [(a, b) for a, b in out
            if not (np.isfinite(a) and np.isfinite(b)) or b - a >= cfg.min_contact_s]


def _foot_mid(markers: MarkerData, side: str, cfg: DetectionConfig) -> np.ndarray | None:
    p = SIDE_PREFIX[side]
    try:
        return 0.5 * (markers.marker(p + cfg.heel) + markers.marker(p + cfg.toe))
    except ValueError:
        return None


_SIDE_FRACTIONS = np.linspace(0.1, 0.9, 9)        # instants of a contact compared


def _sides_of_contacts(plate, spans: np.ndarray, markers, cfg) -> list[tuple[str | None, float]]:
    """Foot on the plate in each contact ``spans`` (k, 2) [s]: (side, confidence).

    The centre of pressure and each foot's heel-toe midpoint (horizontal) are compared at
    nine instants across the contact (10 % ... 90 %); the foot with the smaller median
    distance is on the plate, confidence 1 - nearer / farther."""
    if plate.name in cfg.plate_sides:
        return [(cfg.plate_sides[plate.name], 1.0)] * len(spans)
    if markers is None or not len(spans) or len(markers.t) < 2:
        return [(None, 0.0)] * len(spans)
    at = spans[:, :1] + _SIDE_FRACTIONS * (spans[:, 1:] - spans[:, :1])       # (k, 9)
    ip = np.clip(np.searchsorted(plate.t, at), 0, len(plate.t) - 1)
    cop = plate.cop[ip, :2]                                                   # (k, 9, 2)
    im = np.clip(np.searchsorted(markers.t, at), 0, len(markers.t) - 1)
    inside = (at >= markers.t[0]) & (at <= markers.t[-1])
    d = {}
    for side in ('left', 'right'):
        mid = _foot_mid(markers, side, cfg)
        if mid is None:
            continue
        dist = np.linalg.norm(mid[im, :2] - cop, axis=2)
        dist[~inside] = np.nan
        with pywarnings.catch_warnings():
            pywarnings.simplefilter('ignore', RuntimeWarning)   # all-NaN rows: no markers
            d[side] = np.nanmedian(dist, axis=1)
    out = []
    for k in range(len(spans)):
        dk = {s: float(v[k]) for s, v in d.items() if np.isfinite(v[k])}
        if not dk:
            out.append((None, 0.0))
            continue
        best = min(dk, key=dk.get)
        other = max(dk.values()) if len(dk) > 1 else 2 * dk[best] + 0.1
        out.append((best, float(np.clip(1.0 - dk[best] / max(other, 1e-9), 0.0, 1.0))))
    return out


def plate_events(plate: PlateData, markers: MarkerData | None, cfg: DetectionConfig,
                 warnings: list[str]) -> list[GaitEvent]:
    out = []
    contacts = plate_contacts(plate, cfg)
    spans = np.array([(t_on if np.isfinite(t_on) else plate.t[0],
                       t_off if np.isfinite(t_off) else plate.t[-1])
                      for t_on, t_off in contacts]).reshape(-1, 2)
    for (t_on, t_off), (a, b), (side, conf) in zip(
            contacts, spans, _sides_of_contacts(plate, spans, markers, cfg)):
        if side is None:
            warnings.append(f'{plate.name}: contact {a:.3f}-{b:.3f} s not assigned to a '
                            'foot (no markers; set plate_sides)')
            continue
        if np.isfinite(t_on):
            out.append(GaitEvent(t_on, side, 'heel_strike', 'force_plate', conf, plate.name))
        if np.isfinite(t_off):
            out.append(GaitEvent(t_off, side, 'toe_off', 'force_plate', conf, plate.name))
    return out
