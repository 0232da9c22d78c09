#!/usr/bin/env python3
"""Cost landscape of the step over step length x step time, per model (nominal subject).

At every grid point the COM travel and the step time are held at their values
(``StepProblem.fix_gait``: NLP parameters, one solver for the whole grid) and the effort is
minimised, warm-starting from the nearest solved neighbour. Only converged and verified
points are drawn; the free optimum (the shipped reference, bounds travel >= 0.6 m and
time <= 0.7 s) and the paper's Table 3 gaits are marked. Writes ``cost_landscape_MODEL.png``
and a JSON table. Run: ``scripts/env.sh``-sourced python, e.g.
``python scripts/cost_landscape.py --plot out/``.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'ros_ws', 'src', 'toe_opt'))

from toe_opt.model.anthropometry import Anthropometry  # noqa: E402
from toe_opt.solutions.reference import load_reference  # noqa: E402
from toe_opt.solutions.solution import StepSolution  # noqa: E402
from toe_opt.collocation.transcription import SolveOptions, StepProblem  # noqa: E402

PAPER = {'7link': (0.61, 0.70), '9link': (0.68, 0.63)}     # Table 3: step length, time


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--models', nargs='+', default=['9link', '7link'])
    ap.add_argument('--lengths', nargs='+', type=float, default=[0.5, 0.6, 0.7, 0.8])
    ap.add_argument('--times', nargs='+', type=float, default=[0.5, 0.6, 0.7, 0.8, 0.9])
    ap.add_argument('--plot', metavar='DIR', default='out')
    args = ap.parse_args()
    os.makedirs(args.plot, exist_ok=True)
    for model in args.models:
        p = Anthropometry.from_subject(1.83, 80.0, model)
        pb = StepProblem(p, SolveOptions(nodes_per_domain=11))
        ref = load_reference(model)
        print(f'{model}: solver set-up {pb.prepare(False):.1f} s', flush=True)
        solved = {}
        grid = np.full((len(args.times), len(args.lengths)), np.nan)
        for i, T in enumerate(args.times):
            for j, L in enumerate(args.lengths):
                near = min(solved, key=lambda k: abs(k[0] - i) + abs(k[1] - j), default=None)
                src = solved[near] if near is not None else ref
                pb.fix_gait(L, T)
                pb.warm_start(src.traj, src.params)
                t0 = time.perf_counter()
                traj, st = pb.solve()
                sol = StepSolution.from_problem(pb, traj, st)
                ok = st['success'] and sol.verified
                if ok:
                    solved[(i, j)] = sol
                    grid[i, j] = st['cost']
                print(f'  L={L:.2f} m T={T:.2f} s: {st["status"]:<26}{st["iterations"]:>5} it '
                      f'{time.perf_counter() - t0:6.1f} s cost {st["cost"]:.4f} '
                      f'verified {sol.verified}', flush=True)
        pb.fix_gait()
        s_ref = ref.summary(pb.walker)
        doc = {'model': model, 'lengths_m': args.lengths, 'times_s': args.times,
               'cost': [[None if math.isnan(v) else float(v) for v in r] for r in grid],
               'free_optimum': {'step_length_m': s_ref['step_length_m'],
                                'step_time_s': s_ref['step_time_s'], 'cost': s_ref['cost']},
               'paper': {'step_length_m': PAPER[model][0], 'step_time_s': PAPER[model][1]}}
        with open(os.path.join(args.plot, f'cost_landscape_{model}.json'), 'w') as f:
            json.dump(doc, f, indent=1)
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(6.4, 4.8))
        Lg, Tg = np.meshgrid(args.lengths, args.times)
        if np.isfinite(grid).sum() >= 4:
            cs = ax.contourf(Lg, Tg, np.ma.masked_invalid(grid), levels=12, cmap='viridis')
            fig.colorbar(cs, ax=ax, label='effort (sum of squared torques / m g) [N m^2 s / N]')
        ax.scatter(Lg[np.isfinite(grid)], Tg[np.isfinite(grid)], c='w', s=8, label='verified solve')
        ax.scatter(Lg[~np.isfinite(grid)], Tg[~np.isfinite(grid)], c='r', marker='x', s=30,
                   label='not converged / not verified')
        ax.plot(s_ref['step_length_m'], s_ref['step_time_s'], 'w*', ms=14, mec='k',
                label='optimum with bounds (L >= 0.6 m, T <= 0.7 s)')
        ax.plot(*PAPER[model], 'rs', ms=8, label='paper, Table 3')
        ax.set_xlabel('step length (COM travel) [m]')
        ax.set_ylabel('step time [s]')
        ax.set_title(f'{model}: effort over step length x step time (1.83 m / 80 kg)')
        ax.legend(fontsize=7, loc='upper left')
        path = os.path.join(args.plot, f'cost_landscape_{model}.png')
        fig.savefig(path, dpi=120, bbox_inches='tight')
        plt.close(fig)
        print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
