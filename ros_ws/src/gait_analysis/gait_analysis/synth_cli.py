"""``synth_bag``: a lab bag from a trajectory-optimisation result, with the true events.

Markers (R./L. Heel, MTP, Toe.Tip and V.Sacral) and one plate per foot, several strides of
the optimal gait (legs swapped every step), chosen rates and noise; ``--truth`` gets the
event times in the detect_events JSON form (source "simulation")."""
from __future__ import annotations

import argparse
import math
import sys

from .io.bag_types import BagError
from .io.bag_write import write_lab_bag
from .gait_event import events_to_json
from .json_safe import write_text
from .events.synthetic import synthesize


def _bounded(kind, lo, hi):
    """argparse type: a finite number of ``kind`` in [lo, hi]."""
    def parse(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None
        if not (math.isfinite(v) and lo <= v <= hi):
            raise argparse.ArgumentTypeError(f'{text} is outside [{lo:g}, {hi:g}]')
        return v
    return parse


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='synth_bag', description=__doc__.splitlines()[0])
    src = ap.add_mutually_exclusive_group()
    src.add_argument('--solution', help='a solution JSON (toe_opt solve --json)')
    src.add_argument('--model', choices=('7link', '9link'), default='9link',
                     help="the model's shipped reference solution (default)")
    ap.add_argument('--out', required=True, help='output bag directory')
    ap.add_argument('--truth', help='write the true events here (JSON)')
    ap.add_argument('--steps', type=_bounded(int, 1, 10000), default=8)
    ap.add_argument('--marker-rate', type=_bounded(float, 1.0, 10000.0), default=100.0,
                    help='[Hz]')
    ap.add_argument('--plate-rate', type=_bounded(float, 1.0, 100000.0), default=1000.0,
                    help='[Hz]')
    ap.add_argument('--marker-noise-mm', type=_bounded(float, 0.0, 100.0), default=0.5)
    ap.add_argument('--force-noise-n', type=_bounded(float, 0.0, 1000.0), default=2.0)
    ap.add_argument('--storage', choices=('sqlite3', 'mcap'), default='sqlite3')
    ap.add_argument('--seed', type=int, default=0)
    args = ap.parse_args(argv)
    from toe_opt.model.gait_domains import domains_for
    from toe_opt.solutions.reference import load_reference
    from toe_opt.solutions.solution import StepSolution
    from toe_opt.model.walker import Walker
    try:
        sol = StepSolution.load(args.solution) if args.solution else load_reference(args.model)
    except (OSError, ValueError, KeyError) as exc:
        print(f'error: cannot load the solution: {exc}', file=sys.stderr)
        return 2
    if sol is None:
        print(f'error: no reference solution for {args.model}', file=sys.stderr)
        return 2
    rec = synthesize(sol, Walker(sol.params), [d.contacts for d in domains_for(sol.model)],
                     steps=args.steps, marker_rate_hz=args.marker_rate,
                     plate_rate_hz=args.plate_rate, marker_noise_m=args.marker_noise_mm * 1e-3,
                     force_noise_n=args.force_noise_n, seed=args.seed)
    try:
        counts = write_lab_bag(args.out, rec.markers, rec.plates, storage=args.storage)
    except (FileExistsError, BagError, OSError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    for topic, n in counts.items():
        print(f'{topic}: {n} messages')
    if args.truth:
        write_text(args.truth, events_to_json(rec.truth))
        print(f'wrote {args.truth} ({len(rec.truth)} events)')
    print(f'wrote {args.out}')
    return 0
