"""Detection settings shared by the offline and live detectors. ROS-free.

Forces [N], times [s], heights [m] (z up, in the recording's frame); marker names as
:mod:`..io.marker_sets` recognises them unless set here.
"""
from __future__ import annotations

from dataclasses import dataclass, field


SIDE_PREFIX = {'left': 'L.', 'right': 'R.'}


@dataclass
class DetectionConfig:
    contact_on_n: float = 20.0
    contact_off_n: float = 15.0
    min_contact_s: float = 0.08
    min_flight_s: float = 0.05               # shorter unloaded gaps are one contact
    marker_cutoff_hz: float = 6.0            # Zeni positions
    event_cutoff_hz: float = 30.0            # heights used for the event times
    force_cutoff_hz: float | None = None     # None: threshold the raw force
    min_stride_gap_s: float = 0.5            # between two heel strikes of one foot
    zeni_prominence_m: float = 0.05
    # touch-down / lift levels over the contact height [m] and the impact speed [m/s];
    # None = learnt per trial (see learn_thresholds): from the marker noise in its own
    # stances and its own swing speed, not from one lab's markers
    heel_rise_low_m: float | None = None
    heel_rise_high_m: float | None = None
    impact_speed_m_s: float | None = None    # faster into the last heel_rise_low_m: impact
    # marker names: None = recognised from the recording's marker set (io/marker_sets.py);
    # heel / toe after the side prefix ('Heel' for 'R.Heel') or 'RHEE,LHEE'; pelvis averaged
    heel: str | None = None
    toe: str | None = None
    mtp: str | None = None                   # metatarsal head (optional), as heel / toe
    pelvis: tuple[str, ...] | None = None
    plate_sides: dict = field(default_factory=dict)   # plate name -> 'left'/'right'

    @classmethod
    def for_threshold(cls, contact_on_n: float, **kw) -> 'DetectionConfig':
        """Contact above ``contact_on_n`` [N], off below 3/4 of it (the default 20/15 N)."""
        return cls(contact_on_n=contact_on_n, contact_off_n=0.75 * contact_on_n, **kw)


def parse_plate_sides(entries) -> dict[str, str]:
    """``['plate_0=right', 'plate_1=left']`` -> {plate: side}; ValueError naming the bad
    entry (empty entries are allowed: ROS cannot declare an empty string array)."""
    out = {}
    for e in entries:
        e = str(e).strip()
        if not e:
            continue
        name, sep, side = e.partition('=')
        if not sep or not name.strip() or side.strip() not in ('left', 'right'):
            raise ValueError(f'plate_sides entry {e!r}: expected PLATE=left or PLATE=right')
        out[name.strip()] = side.strip()
    return out
