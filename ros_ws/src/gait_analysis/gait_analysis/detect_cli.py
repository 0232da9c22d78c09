"""``detect_events BAG --json OUT``: gait events of a lab bag, for scripts.

JSON: a list of events with keys side, type, time_s, source (and confidence, source_id);
``--csv`` writes the same as a table, ``--events-bag`` as a bag of toe_msgs/GaitEvent.
Warnings (missing topics, NaN or dropped frames, out-of-order stamps, a truncated bag) go
to stderr. Exit status: 0 with events written; 1 when no events were found or an output could
not be written; 2 for bad arguments or a bag that cannot be read (one line, no traceback)."""
from __future__ import annotations

import argparse
import math
import sys

from rosbags.rosbag2 import WriterError

from .io.bag_read import read_lab_bag
from .io.bag_types import DEFAULT_MOCAP_TOPIC, BagError
from .io.bag_write import write_events_bag
from .events.forked import default_workers
from .events.offline import DetectionConfig, detect_events, parse_plate_sides
from .io.lab_data import LabDataError
from .gait_event import events_to_csv, events_to_json
from .json_safe import write_text


def add_config_args(ap) -> None:
    ap.add_argument('--mocap-topic', default=DEFAULT_MOCAP_TOPIC)
    ap.add_argument('--plate-topics', nargs='*', default=None,
                    help='ForcePlate topics (default: every ForcePlate topic in the bag)')
    ap.add_argument('--plate-side', action='append', default=[], metavar='PLATE=SIDE',
                    help='foot on a plate when no markers tell (e.g. plate_0=right)')
    ap.add_argument('--threshold', type=_force, default=20.0, help='contact on above [N]')
    ap.add_argument('--heel', default=None, help="heel marker: name after 'R.'/'L.' (Heel), or "
                    "RIGHT,LEFT names (RHEE,LHEE); default: recognised from the marker set")
    ap.add_argument('--toe', default=None, help='toe marker, as --heel (default: recognised)')
    ap.add_argument('--pelvis', nargs='+', default=None,
                    help='pelvis marker(s), averaged (default: sacrum, else both PSIS / ASIS)')


def _force(text: str) -> float:
    v = float(text)
    if not (math.isfinite(v) and 0 < v < 5000):
        raise argparse.ArgumentTypeError(f'a force in (0, 5000) N, got {text}')
    return v


def config_from(args) -> DetectionConfig:
    """ValueError for a bad --plate-side entry."""
    sides = parse_plate_sides(args.plate_side)
    return DetectionConfig.for_threshold(args.threshold, heel=args.heel, toe=args.toe,
                                         pelvis=tuple(args.pelvis) if args.pelvis else None,
                                         plate_sides=sides)


def _progress(k, n):
    print(f'\r  reading {k}/{n} messages', end='', file=sys.stderr, flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='detect_events', description=__doc__.splitlines()[0])
    ap.add_argument('bag')
    ap.add_argument('--json', help='write events here')
    ap.add_argument('--csv', help='write events here as CSV')
    ap.add_argument('--events-bag', help='write events here as a bag (toe_msgs/GaitEvent on '
                    '/gait_events/events)')
    add_config_args(ap)
    ap.add_argument('--workers', type=int, choices=(1, 2), default=default_workers(),
                    help='processes: 2 finds the left foot in a forked child beside the '
                    'right on recordings of 2 min or more (default: 2 with two cores)')
    args = ap.parse_args(argv)
    try:
        cfg = config_from(args)
    except ValueError as exc:
        ap.error(str(exc))
    try:
        lab = read_lab_bag(args.bag, args.mocap_topic, args.plate_topics, progress=_progress)
        print('', file=sys.stderr)
        events, warnings = detect_events(lab.markers, lab.plates, cfg, workers=args.workers)
    except (BagError, LabDataError, ValueError) as exc:
        print(f'\nerror: {args.bag}: {exc}', file=sys.stderr)
        return 2
    for w in lab.warnings + warnings:
        kind = 'info' if w.startswith('markers (') else 'warning'
        print(f'{kind}: {w}', file=sys.stderr)
    by = {}
    for e in events:
        by[(e.source, e.side, e.type)] = by.get((e.source, e.side, e.type), 0) + 1
    for (src, side, typ), n in sorted(by.items()):
        print(f'{src:<12}{side:<7}{typ:<14}{n:>4}')
    if not events:                                        # nothing to write that means data
        print(f'error: {args.bag}: no gait events found (see the warnings); nothing written',
              file=sys.stderr)
        return 1
    try:
        if args.json:
            write_text(args.json, events_to_json(events))
            print(f'wrote {args.json}')
        if args.csv:
            write_text(args.csv, events_to_csv(events))
            print(f'wrote {args.csv}')
        if args.events_bag:
            n = write_events_bag(args.events_bag, events)
            print(f'wrote {args.events_bag} ({n} events)')
    except (OSError, WriterError) as exc:
        print(f'error: cannot write the events: {exc}', file=sys.stderr)
        return 1
    if not lab.complete:
        print(f'error: {args.bag}: the bag is damaged; the events come from the part that '
              'could be read', file=sys.stderr)
        return 1
    return 0
