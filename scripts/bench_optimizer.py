#!/usr/bin/env python3
"""Optimizer benchmark: NLP size, solver set-up, IPOPT iterations and wall time per model for

- the built-in guess (shipped reference, scaled to the subject) for the nominal subject and
  for another one (1.70 m / 65 kg),
- a warm re-solve after a 5 % mass change and after a 5 % height change,
- the generic interpolation guess,

all at 11 points per domain, each result with its independent verification (toe_opt.verification.verify).
Solver set-up (symbolic derivatives, SX-expanded NLP) is timed in this process (cold, and the
warm twin that reuses the cold solver's derivative functions) and in a fresh process. Targets (issue #13, this 2-core machine): 9-link from the built-in
guess for 1.70 m / 65 kg <= 5 s and <= 150 iterations; warm re-solve after a 5 % change <= 1 s;
generic guess converges; set-up in a second process <= 5 s (not met: see README).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'ros_ws', 'src', 'toe_opt'))

from toe_opt.model.anthropometry import Anthropometry  # noqa: E402
from toe_opt.solutions.reference import builtin_guess  # noqa: E402
from toe_opt.solutions.solution import StepSolution  # noqa: E402
from toe_opt.collocation.transcription import SolveOptions, StepProblem  # noqa: E402


def row(label, pb, traj, st):
    sol = StepSolution.from_problem(pb, traj, st)
    print(f'  {label:<36}{st["status"]:<26}{st["iterations"]:>5} it {st["solve_time_s"]:>7.2f} s'
          f'  cost {st["cost"]:.4f}  verified {sol.verified}', flush=True)


def setup_only(model: str, nodes: int) -> None:
    t0 = time.perf_counter()
    pb = StepProblem(Anthropometry.from_subject(1.83, 80.0, model),
                     SolveOptions(nodes_per_domain=nodes))
    t1 = time.perf_counter()
    t2 = pb.prepare(True)
    print(f'{t1 - t0:.2f} {t2:.2f}')


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--models', nargs='+', default=['9link', '7link'])
    ap.add_argument('--nodes-per-domain', type=int, default=11)
    ap.add_argument('--setup-only', metavar='MODEL', help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.setup_only:
        setup_only(args.setup_only, args.nodes_per_domain)
        return 0
    opts = SolveOptions(nodes_per_domain=args.nodes_per_domain)
    for model in args.models:
        nominal = Anthropometry.from_subject(1.83, 80.0, model)
        t0 = time.perf_counter()
        pb = StepProblem(nominal, opts)
        build = time.perf_counter() - t0
        print(f'{model}: {pb.opti.nx} variables, {pb.opti.ng} constraints, '
              f'{len(pb.domains)} domains x {opts.nodes_per_domain} points; NLP graph {build:.1f} s',
              flush=True)
        cmd = [sys.executable, __file__, '--setup-only', model,
               '--nodes-per-domain', str(opts.nodes_per_domain)]
        print(f'  solver set-up here: cold {pb.prepare(False):.1f} s, warm twin '
              f'{pb.prepare(True):.1f} s', flush=True)
        fresh = subprocess.run(cmd, capture_output=True, text=True).stdout.split()
        print(f'  solver set-up in a fresh process: NLP graph {fresh[0]} s + solver {fresh[1]} s',
              flush=True)
        used = builtin_guess(pb)
        traj, st = pb.solve()
        row(f'built-in guess ({used}), 1.83/80', pb, traj, st)
        other = Anthropometry.from_subject(1.70, 65.0, model)
        pb.set_subject(other)
        used = builtin_guess(pb)
        traj, st = pb.solve()
        row(f'built-in guess ({used}), 1.70/65', pb, traj, st)
        for h, m, label in ((1.70, 68.25, 'warm, mass +5 % (68.25 kg)'),
                            (1.615, 65.0, 'warm, height -5 % (1.615 m)')):
            pb.set_subject(Anthropometry.from_subject(h, m, model))
            pb.warm_start(traj, other)
            t2, st2 = pb.solve()
            row(label, pb, t2, st2)
        pb.set_subject(nominal)
        pb.interpolation_guess()
        traj, st = pb.solve()
        row('generic interpolation guess', pb, traj, st)
    return 0


if __name__ == '__main__':
    sys.exit(main())
