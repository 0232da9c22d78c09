#!/usr/bin/env python3
"""Regenerate the shipped reference solutions (the built-in initial guesses) from the generic
interpolation guess.

The step NLP has several local optima (the walker may spend the step mostly in single or
mostly in double support), so every model is solved from a small grid of generic guesses
(step length x step time) and the lowest-cost solution that converged *and* passed the
independent verification (toe_opt.verification.verify) is kept. Prints one line per start. Run: ``scripts/env.sh``-sourced python, or ``scripts/make_reference.py``.

``--toe passive`` / ``--toe per-domain`` make the spring-toe references (9-link) from the
actuated one: the passive spring fixed at each of ``--springs`` (Nm/deg), then k freed from
every verified one; the per-domain device warm from the passive reference and from the
actuated one. The lowest verified cost is kept in either case. With ``--sequence`` (another
contact sequence of gait_domains.SEQUENCES) the spring references of that sequence are made
the same way, from that sequence's own references where they exist, else from the paper
sequence's (resequenced: the motion kept, the domain boundaries moved).

``--refresh`` re-solves the existing references of ``--models`` (and ``--toe``) warm from
themselves after a change of the transcription, keeping each only if it converges and passes
verification (the result is still a descendant of the generic-guess path).
"""
from __future__ import annotations

import argparse
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'ros_ws', 'src', 'toe_opt'))

from toe_opt.model.anthropometry import Anthropometry  # noqa: E402
from toe_opt.solutions.reference import (load_reference, reference_path,  # noqa: E402
                                         sequence_reference, start_from)
from toe_opt.model.stiffness import DEG  # noqa: E402
from toe_opt.solutions.solution import StepSolution  # noqa: E402
from toe_opt.collocation.transcription import SolveOptions, StepProblem  # noqa: E402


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
    ap.add_argument('--toe', choices=('actuated', 'passive', 'per-domain'), default='actuated')
    ap.add_argument('--springs', nargs='+', type=float, default=[0.56, 0.98, 1.4],
                    help='--toe passive: fixed springs [Nm/deg] to start from')
    ap.add_argument('--sequence', default='paper',
                    help='--toe passive / per-domain: the 9-link contact sequence')
    ap.add_argument('--refresh', action='store_true',
                    help='re-solve the existing references warm (after a formulation change)')
    args = ap.parse_args()
    if args.refresh:
        return refresh(args)
    if args.toe != 'actuated':
        return spring_reference(args)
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


def refresh(args) -> int:
    status = 0
    for model in args.models:
        toe = args.toe if model == '9link' else 'actuated'
        old = load_reference(model, toe)
        if old is None:
            print(f'{model} {toe}: no reference to refresh', file=sys.stderr)
            status = 1
            continue
        pb = StepProblem(old.params, SolveOptions(nodes_per_domain=old.traj.q[0].shape[1],
                                                  max_iter=args.max_iter, toe=toe))
        pb.warm_start(old.traj, old.params, dual=False)
        t0 = time.perf_counter()
        traj, st = pb.solve()
        sol = StepSolution.from_problem(pb, traj, st)
        print(f'{model} {toe}: {st["status"]} {st["iterations"]} it '
              f'{time.perf_counter() - t0:.1f} s cost {old.stats["cost"]:.4f} -> '
              f'{st["cost"]:.4f} verified {sol.verified}', flush=True)
        if st['success'] and sol.verified:
            sol.save(reference_path(model, toe), pb.walker)
        else:
            status = 1
    return status


def spring_reference(args) -> int:
    """The passive or per-domain 9-link reference of ``args.sequence``, from the shipped
    references (that sequence's own first, else the paper sequence's)."""
    seq = args.sequence
    params = Anthropometry.from_subject(1.83, 80.0, '9link')
    pb = StepProblem(params, SolveOptions(nodes_per_domain=11, max_iter=args.max_iter,
                                          toe=args.toe, sequence=seq))

    def ref(toe):
        return sequence_reference('9link', toe, seq)
    actuated = ref('actuated')
    best = None

    def run(k, seed, label):
        nonlocal best
        t0 = time.perf_counter()
        pb.fix_stiffness(k)
        # primal-dual warm start only from a solution of this same NLP (a spring's)
        start_from(pb, seed, dual=seed.toe_model == args.toe)
        traj, st = pb.solve()
        sol = StepSolution.from_problem(pb, traj, st)
        ks = ' '.join(f'{v * DEG:.3f}' for v in traj.stiffness)
        print(f'  {label}: {st["status"]} {st["iterations"]} it {time.perf_counter() - t0:.1f} s '
              f'cost {st["cost"]:.4f} k [{ks}] Nm/deg verified {sol.verified}', flush=True)
        ok = st['success'] and sol.verified
        if ok and k is None and (best is None or st['cost'] < best.stats['cost']):
            best = sol
        return sol if ok else None

    if args.toe == 'passive' and seq == 'paper':
        for k in args.springs:
            fixed = run(k / DEG, actuated, f'k = {k} Nm/deg from the actuated reference')
            if fixed is not None:
                run(None, fixed, f'k free from {k} Nm/deg')
    else:
        seeds = (('passive', ref('passive')),) if args.toe == 'passive' else \
            (('passive', ref('passive')), ('actuated', actuated))
        for name, seed in seeds:
            if seed is not None:
                run(None, seed, f'k free from the {name} reference ({seed.sequence})')
    if best is None:
        print(f'9link {args.toe} {seq}: no start converged and verified; reference left '
              'unchanged', file=sys.stderr)
        return 1
    path = reference_path('9link', args.toe, seq)
    best.save(path, pb.walker)
    print(f'9link {args.toe} {seq}: kept cost {best.stats["cost"]:.4f} -> {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
