#!/usr/bin/env python3
"""Sweep benchmark: wall time of the same height/mass sweep with 1 and with 2 Dask workers
(LocalCluster, one single-threaded worker process each; solver set-up included, since every
worker builds its own). Defaults: the paper's design at 11 points per domain, 9-link."""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import json

HERE = os.path.dirname(os.path.abspath(__file__))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--model', default='9link')
    ap.add_argument('--nodes-per-domain', default='11')
    ap.add_argument('--heights', default='1.62:1.83:0.02')
    ap.add_argument('--masses', default='75:85:1')
    ap.add_argument('--workers', nargs='+', type=int, default=[1, 2])
    args = ap.parse_args()
    for n in args.workers:
        out = os.path.join(tempfile.mkdtemp(prefix='toetune-sweep-'), 'sweep.json')
        r = subprocess.run([os.path.join(HERE, 'run'), 'toe_opt', 'sweep', '--model', args.model,
                            '--nodes-per-domain', args.nodes_per_domain, '--heights', args.heights,
                            '--masses', args.masses, '--workers', str(n), '--json', out],
                           capture_output=True, text=True)
        if not os.path.exists(out):
            print(r.stdout[-3000:], r.stderr[-3000:], file=sys.stderr)
            return 1
        doc = json.load(open(out))
        solve = sum(p['solve_time_s'] for p in doc['points'])
        its = sum(p['iterations'] for p in doc['points'])
        print(f'{n} worker(s): wall {doc["wall_time_s"]:.1f} s for {doc["n_points"]} points '
              f'({doc["n_converged"]} converged; {its} IPOPT iterations, {solve:.1f} s inside IPOPT)',
              flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
