"""Per-stride stance timing from an event list file.

``ros2 run gait_analysis stride_report EVENTS.json [--json OUT]`` reads the JSON event list
(as written by ``detect_events``, see :mod:`gait_analysis.gait_event`) and prints one line per
stride plus the mean ± SD per side.
"""
from __future__ import annotations

import argparse
import sys

from .gait_event import events_from_json
from .json_safe import write_json
from .study.spatiotemporal import strides, summarize


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='stride_report', description=__doc__.splitlines()[0])
    ap.add_argument('events', help='JSON event list')
    ap.add_argument('--json', help='write strides and summary to this file')
    args = ap.parse_args(argv)
    try:
        with open(args.events) as f:
            evs = events_from_json(f.read())
    except (OSError, ValueError) as exc:
        print(f'stride_report: error: {exc}', file=sys.stderr)
        return 2
    items = strides(evs)
    if not items:
        print('stride_report: no complete stride (need heel strike, toe-off, heel strike '
              'of one side)', file=sys.stderr)
        return 1
    print(f'{"side":<6}{"start [s]":>10}{"stride [s]":>11}{"stance [s]":>11}{"swing [s]":>10}'
          f'{"stance %":>9}{"heel-off %":>11}')
    for s in items:
        print(f'{s.side:<6}{s.t_start_s:>10.3f}{s.stride_time_s:>11.3f}{s.stance_time_s:>11.3f}'
              f'{s.swing_time_s:>10.3f}{s.stance_percent:>9.1f}{s.heel_off_percent:>11.1f}')
    summary = {side: summarize([s for s in items if s.side == side]) for side in ('left', 'right')}
    for side, summ in summary.items():
        st = summ['stance_time_s']
        if st['n']:
            print(f'{side}: stance {st["mean"]:.3f} ± {st["sd"]:.3f} s over {st["n"]} strides')
    if args.json:
        write_json(args.json, {'strides': [s.to_dict() for s in items], 'summary': summary})
    return 0


if __name__ == '__main__':
    sys.exit(main())
