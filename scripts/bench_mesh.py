#!/usr/bin/env python3
"""Mesh convergence: the nominal step (1.83 m / 80 kg) at 11, 21 and 41 points per domain.

Each mesh starts from the previous mesh's solution resampled onto it (the first from the
shipped reference). Prints per mesh: IPOPT status, iterations, solve time, cost, push-off
stiffness, domain durations and the verification, then the differences against the finest
mesh. Targets (issue #13): cost within 3 %, push-off stiffness within 10 %, domain durations
within 10 ms. ``--json OUT`` keeps the table.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'ros_ws', 'src', 'toe_opt'))

from toe_opt.model.anthropometry import Anthropometry  # noqa: E402
from toe_opt.solutions.reference import load_reference  # noqa: E402
from toe_opt.solutions.solution import StepSolution  # noqa: E402
from toe_opt.collocation.transcription import SolveOptions, StepProblem  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--models', nargs='+', default=['9link', '7link'])
    ap.add_argument('--meshes', nargs='+', type=int, default=[11, 21, 41])
    ap.add_argument('--json', help='write the results here')
    args = ap.parse_args()
    out = {}
    for model in args.models:
        p = Anthropometry.from_subject(1.83, 80.0, model)
        prev = load_reference(model)
        rows = []
        for n in args.meshes:
            t0 = time.perf_counter()
            pb = StepProblem(p, SolveOptions(nodes_per_domain=n))
            pb.warm_start(prev.traj, prev.params)
            setup = pb.prepare()
            traj, st = pb.solve()
            sol = StepSolution.from_problem(pb, traj, st)
            s = sol.summary(pb.walker)
            r = {'nodes_per_domain': n, 'status': st['status'], 'iterations': st['iterations'],
                 'setup_s': setup, 'solve_s': st['solve_time_s'], 'cost': st['cost'],
                 'push_off_nm_per_deg': s['push_off_stiffness_nm_per_deg'],
                 'durations_s': [float(v) for v in traj.durations],
                 'step_length_m': s['step_length_m'], 'step_time_s': s['step_time_s'],
                 'verified': sol.verified, 'wall_s': time.perf_counter() - t0}
            rows.append(r)
            k = '-' if r['push_off_nm_per_deg'] is None else f'{r["push_off_nm_per_deg"]:.3f}'
            print(f'{model} N={n:<3} {st["status"]:<24}{st["iterations"]:>5} it '
                  f'{st["solve_time_s"]:>7.1f} s (set-up {setup:.1f} s)  cost {st["cost"]:.4f}  '
                  f'k_po {k} Nm/deg  durations ['
                  + ' '.join(f'{v:.3f}' for v in traj.durations) + f'] s  verified {sol.verified}',
                  flush=True)
            if st['success']:
                prev = sol
        fine = rows[-1]
        for r in rows[:-1]:
            dc = abs(r['cost'] - fine['cost']) / fine['cost']
            kp = (abs(r['push_off_nm_per_deg'] - fine['push_off_nm_per_deg'])
                  / abs(fine['push_off_nm_per_deg'])) if fine['push_off_nm_per_deg'] else None
            dd = max(abs(a - b) for a, b in zip(r['durations_s'], fine['durations_s']))
            r['vs_finest'] = {'cost_rel': dc, 'push_off_rel': kp, 'max_duration_diff_s': dd}
            print(f'  N={r["nodes_per_domain"]} vs N={fine["nodes_per_domain"]}: cost '
                  f'{100 * dc:.2f} % (target 3 %), push-off '
                  + ('-' if kp is None else f'{100 * kp:.1f} %') + ' (target 10 %), durations '
                  f'{1000 * dd:.1f} ms (target 10 ms)', flush=True)
        out[model] = rows
    if args.json:
        with open(args.json, 'w') as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == '__main__':
    sys.exit(main())
