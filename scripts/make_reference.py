#!/usr/bin/env python3
"""Regenerate the shipped reference solutions (the built-in initial guesses) from the generic
interpolation guess.

The step NLP has several local optima (the walker may spend the step mostly in single or
mostly in double support), so every model is solved from a small grid of generic guesses
(step length x step time) and the lowest-cost solution that converged *and* passed the
independent verification (toe_opt.verify) is kept. Prints one line per start. Run: ``scripts/env.sh``-sourced python, or ``scripts/make_reference.py``.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'ros_ws', 'src', 'toe_opt'))

from toe_opt.anthropometry import Anthropometry  # noqa: E402
from toe_opt.reference import reference_path  # noqa: E402
from toe_opt.solution import StepSolution  # noqa: E402
from toe_opt.transcription import SolveOptions, StepProblem  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--models', nargs='+', default=['7link', '9link'])
    ap.add_argument('--lengths', nargs='+', type=float, default=[0.6, 0.7])
    ap.add_argument('--times', nargs='+', type=float, default=[0.5, 0.6, 0.7])
    ap.add_argument('--max-iter', type=int, default=1000)
    ap.add_argument('--fine-mesh', type=int, default=0, metavar='N',
                    help='also solve each generic guess on N points per domain first and '
                    'carry that solution to the 11-point mesh (a finer mesh can reach a basin '
                    'the coarse one misses: 9-link, N = 21)')
    args = ap.parse_args()
    for model in args.models:
        pb = StepProblem(Anthropometry.from_subject(1.83, 80.0, model),
                         SolveOptions(nodes_per_domain=11, max_iter=args.max_iter))
        print(f'{model}: solver set-up {pb.prepare(False):.1f} s', flush=True)
        fine = StepProblem(pb.p, SolveOptions(nodes_per_domain=args.fine_mesh,
                                              max_iter=args.max_iter)) if args.fine_mesh else None
        best = None
        starts = [(L, T, False) for L in args.lengths for T in args.times]
        if fine is not None:
            starts += [(L, T, True) for L in args.lengths for T in args.times]
        for L, T, via_fine in starts:
            t0 = time.perf_counter()
            if via_fine:
                fine.interpolation_guess(L, T)
                ftraj, fst = fine.solve()
                print(f'  guess L={L} T={T} on {args.fine_mesh} points: {fst["status"]} '
                      f'{fst["iterations"]} it cost {fst["cost"]:.4f}', flush=True)
                if not fst['success']:
                    continue
                pb.warm_start(ftraj, fine.p)
            else:
                pb.interpolation_guess(L, T)
            traj, st = pb.solve()
            sol = StepSolution.from_problem(pb, traj, st)
            s = sol.summary(pb.walker)
            durs = ' '.join(f'{d["t_end_s"] - d["t_start_s"]:.3f}' for d in s['domains'])
            print(f'  guess L={L} T={T}{" via the fine mesh" if via_fine else ""}: '
                  f'{st["status"]} {st["iterations"]} it '
                  f'{time.perf_counter() - t0:.1f} s cost {st["cost"]:.4f} '
                  f'verified {sol.verified} step {s["step_length_m"]:.3f} m '
                  f'{s["step_time_s"]:.3f} s domains [{durs}] s', flush=True)
            if st['success'] and sol.verified and \
                    (best is None or st['cost'] < best.stats['cost']):
                best = sol
        if best is None:
            print(f'{model}: no start converged and verified; reference left unchanged', file=sys.stderr)
            continue
        best.save(reference_path(model), pb.walker)
        print(f'{model}: kept cost {best.stats["cost"]:.4f} -> {reference_path(model)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
