#!/usr/bin/env python3
"""Optimizer benchmark: NLP size, IPOPT iterations and wall time per model, for

- the built-in guess (shipped reference, scaled to the subject),
- the generic interpolation guess,
- a warm re-solve after a 5 % mass change (80 -> 84 kg) and a 5 % height change,

all at 11 points per domain. Solver set-up (symbolic derivatives, once per process and
structure) is printed separately from the solve times. Targets (issue #3, this 2-core machine):
9-link from the built-in guess <= 5 s and <= 150 iterations, warm re-solve after a 5 % mass
change <= 1 s, generic guess converges.
"""
from __future__ import annotations

import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'ros_ws', 'src', 'toe_opt'))

from toe_opt.anthropometry import Anthropometry  # noqa: E402
from toe_opt.reference import builtin_guess  # noqa: E402
from toe_opt.transcription import SolveOptions, StepProblem  # noqa: E402


def row(label, st):
    print(f'  {label:<34}{st["status"]:<28}{st["iterations"]:>6} it {st["solve_time_s"]:>8.2f} s'
          f'   cost {st["cost"]:.4f}', flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--models', nargs='+', default=['9link', '7link'])
    ap.add_argument('--nodes-per-domain', type=int, default=11)
    args = ap.parse_args()
    opts = SolveOptions(nodes_per_domain=args.nodes_per_domain)
    for model in args.models:
        nominal = Anthropometry.from_subject(1.83, 80.0, model)
        pb = StepProblem(nominal, opts)
        print(f'{model}: {pb.opti.nx} variables, {pb.opti.ng} constraints, '
              f'{len(pb.domains)} domains x {opts.nodes_per_domain} points', flush=True)
        print(f'  solver set-up: cold {pb.prepare(False):.1f} s, warm {pb.prepare(True):.1f} s'
              ' (once per process)', flush=True)
        used = builtin_guess(pb)
        traj, st = pb.solve()
        row(f'built-in guess ({used})', st)
        for h, m, label in ((1.83, 84.0, 'warm, mass +5 % (84 kg)'),
                            (1.74, 80.0, 'warm, height -5 % (1.74 m)')):
            pb.set_subject(Anthropometry.from_subject(h, m, model))
            pb.warm_start(traj, nominal)
            row(label, pb.solve()[1])
        pb.set_subject(nominal)
        pb.interpolation_guess()
        row('generic interpolation guess', pb.solve()[1])
    return 0


if __name__ == '__main__':
    sys.exit(main())
