#!/usr/bin/env python3
"""Benchmark: wall time of the spring curve J(k) (default grid, 3 starts) at 1.83 m / 80 kg.

Prints the solver set-up, every solve (start kind, iterations, seconds) and the totals: the
wall time, the number of solves and the share of points converged and verified. Target
(issue "device tuning"): the default grid in at most 5 minutes on this machine.
Run with the workspace sourced: ``scripts/bench_spring_curve.py [--starts N] [--json OUT]``.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import sys
import time

from toe_opt.model.anthropometry import Anthropometry
from toe_opt.tuning.spring_curve import DEFAULT_GRID_NM_PER_DEG, compute_curve, curve_json


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--starts', type=int, default=3)
    ap.add_argument('--height', type=float, default=1.83)
    ap.add_argument('--mass', type=float, default=80.0)
    ap.add_argument('--json', help='also write the curve document here')
    args = ap.parse_args()
    lines = []

    def log(s):
        lines.append(s)
        print(s, flush=True)

    params = Anthropometry.from_subject(args.height, args.mass, '9link')
    t0 = time.perf_counter()
    curve = compute_curve(params, DEFAULT_GRID_NM_PER_DEG, args.starts, log=log)
    wall = time.perf_counter() - t0
    doc = curve_json(curve)
    solves = [ln for ln in lines if re.search(r' it +[0-9.]+ s ', ln)]
    secs = [float(re.search(r' it +([0-9.]+) s ', ln).group(1)) for ln in solves]
    its = [int(re.search(r'(\d+) it ', ln).group(1)) for ln in solves]
    ok = sum(1 for p in doc['points'] if p['verified'])
    print(f'\nspring curve: {len(doc["points"])} points x {args.starts} starts, '
          f'{len(solves)} solves ({sum(its)} IPOPT iterations, {sum(secs):.0f} s in IPOPT)')
    print(f'wall time {wall:.0f} s (target <= 300 s); points converged and verified '
          f'{ok}/{len(doc["points"])}; k* {doc["optimum"]["k_nm_per_deg"]} Nm/deg '
          f'({doc["optimum"]["note"]})')
    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, 'w') as f:
            json.dump(doc, f, indent=1)
    return 0


if __name__ == '__main__':
    sys.exit(main())
