#!/usr/bin/env python3
"""IPOPT's barrier rule on a far start: the free hinge (k = 0) of small bodies solved from the
shipped 1.83 m / 80 kg passive reference, with the adaptive barrier (the project's default
for such starts) and the monotone one, side by side.

Usage: python scripts/barrier_probe.py [--bodies 1.60:40 1.60:49 1.62:59] [--mu adaptive
       monotone] [--max-iter 400]   (after `source scripts/env.sh`)

Why: in the per-subject chains these solves took 90-232 s at three bodies (about 1 s per
iteration against 0.06 s normally: the adaptive barrier rose to mu ~ 1e5, IPOPT's Hessian
regularisation to ~1e13 and MUMPS reallocated its workspace). Printed per body and rule:
IPOPT status, iterations, solve time, cost and the verification verdict, with the machine.
A probe: nothing in the project reads its output.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

from toe_opt.collocation import ipopt_solver
from toe_opt.collocation.options import SolveOptions
from toe_opt.machine import cpu_name
from toe_opt.model.anthropometry import Anthropometry
from toe_opt.tuning.curve_solves import Runner


def _body(text: str) -> tuple[float, float]:
    h, m = text.split(':')
    return float(h), float(m)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--bodies', nargs='+', type=_body,
                    default=[(1.60, 40.0), (1.60, 49.0), (1.62, 59.0)], metavar='H:M')
    ap.add_argument('--mu', nargs='+', default=['adaptive', 'monotone'],
                    choices=['adaptive', 'monotone'])
    ap.add_argument('--max-iter', type=int, default=400)
    args = ap.parse_args()
    print(f'machine: {os.cpu_count()} cores, {cpu_name()}', flush=True)
    default_options = ipopt_solver.ipopt_options
    opts = SolveOptions(toe='passive', max_iter=args.max_iter)
    run = None
    for mu in args.mu:
        # the rule for this run's solves; a warm start's own settings are left as they are
        ipopt_solver.ipopt_options = (lambda o, warm, mu=mu: {
            **default_options(o, warm), **({} if warm else {'mu_strategy': mu})})
        for h, m in args.bodies:
            p = Anthropometry.from_subject(h, m, '9link')
            if run is None:
                run = Runner(p, opts, lambda s: None)
            run.set_subject(p)
            t0 = time.perf_counter()
            st, sol = run.solve(0.0, 'reference', run.ref)
            status = 'converged' if st.converged else 'not converged'
            print(f'{h:.2f} m / {m:.1f} kg  k 0  mu {mu:<9} {status:<13} {st.iterations:4d} it '
                  f'{time.perf_counter() - t0:7.1f} s  cost {st.cost:.4f}  '
                  f'{"verified" if st.verified else "NOT verified"}', flush=True)
    ipopt_solver.ipopt_options = default_options
    return 0


if __name__ == '__main__':
    sys.exit(main())
