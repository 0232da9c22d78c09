"""The gait-event record shared by detection and analysis, and its JSON form.

JSON: a list of objects with keys ``side`` ("left"/"right"), ``type`` ("heel_strike",
"foot_flat", "heel_off", "toe_off", "toe_strike", "toe_joint_off"), ``time_s`` (seconds,
the recording's clock), ``source`` ("force_plate", "markers", "simulation") and optionally
``confidence`` in [0, 1].
"""
from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import asdict, dataclass

SIDES = ('left', 'right')
TYPES = ('heel_strike', 'foot_flat', 'heel_off', 'toe_off', 'toe_strike', 'toe_joint_off')
SOURCES = ('force_plate', 'markers', 'simulation')


@dataclass(frozen=True, order=True)
class GaitEvent:
    """One gait event; ``time_s`` first so that events sort by time."""

    time_s: float
    side: str
    type: str
    source: str = 'markers'
    confidence: float = 1.0
    source_id: str = ''          # e.g. the force plate's name, or the marker used

    def __post_init__(self):
        if self.side not in SIDES:
            raise ValueError(f'side must be one of {SIDES}, got {self.side!r}')
        if self.type not in TYPES:
            raise ValueError(f'type must be one of {TYPES}, got {self.type!r}')
        if self.source not in SOURCES:
            raise ValueError(f'source must be one of {SOURCES}, got {self.source!r}')
        if not math.isfinite(self.time_s):
            raise ValueError(f'event time must be finite, got {self.time_s!r}')


def sort_events(events) -> list[GaitEvent]:
    """Events in GaitEvent order (time first), by a tuple key: faster than the dataclass
    comparisons for long recordings."""
    return sorted(events, key=lambda e: (e.time_s, e.side, e.type, e.source, e.confidence,
                                         e.source_id))


def events_from_json(text: str) -> list[GaitEvent]:
    """Parse the JSON list form; raises ``ValueError`` naming the bad entry."""
    data = json.loads(text)
    if isinstance(data, dict) and 'events' in data:
        data = data['events']
    if not isinstance(data, list):
        raise ValueError('expected a JSON list of events')
    out = []
    for i, e in enumerate(data):
        try:
            out.append(GaitEvent(time_s=float(e['time_s']), side=e['side'], type=e['type'],
                                 source=e.get('source', 'markers'),
                                 confidence=float(e.get('confidence', 1.0)),
                                 source_id=str(e.get('source_id', ''))))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f'event #{i}: {exc}') from exc
    return sorted(out)


def events_to_json(events) -> str:
    return json.dumps([asdict(e) for e in sort_events(events)], indent=1)


CSV_COLUMNS = ('time_s', 'side', 'type', 'source', 'confidence', 'source_id')


def events_to_csv(events) -> str:
    """The same records as a CSV table (header ``CSV_COLUMNS``)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS)
    w.writeheader()
    w.writerows(asdict(e) for e in sort_events(events))
    return buf.getvalue()
