"""``ros2 run toe_opt solve``: optimise one walking step and report the toe stiffness.

Prints IPOPT progress, a summary like the paper's Table 3, the per-domain stiffness and the
independent verification of the solution (toe_opt.verification.verify); ``--json PATH`` saves the solution
(JSON + .npz arrays), ``--plot DIR`` writes the figures.
Exit status 0 when IPOPT converged and the solution is verified, 1 otherwise, 2 on bad
arguments.
"""
from __future__ import annotations

import argparse
import sys

from .model.anthropometry import Anthropometry
from .model.gait_domains import sequences_for
from .optimizer_requests import gait_options
from .solutions.reference import builtin_guess, load_reference, start_from
from .tuning.speed_ramp import solve_along_ramp
from .model.toe_models import TOE_MODELS
from .solutions.solution import StepSolution
from .model.stiffness import DEG
from .collocation.ipopt_solver import derivatives_note
from .collocation.transcription import SolveOptions, StepProblem
from .verification.checks import Verification


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='solve', description=__doc__.splitlines()[0])
    ap.add_argument('--model', choices=('7link', '9link'), default='9link')
    ap.add_argument('--height', type=float, default=1.83, help='body height [m]')
    ap.add_argument('--mass', type=float, default=80.0, help='body mass [kg]')
    ap.add_argument('--nodes-per-domain', type=int, default=11, help='odd, >= 3')
    ap.add_argument('--min-travel', type=float, default=0.6, help='minimum COM travel [m]')
    ap.add_argument('--max-step-time', type=float, default=0.7, help='[s]')
    ap.add_argument('--max-iter', type=int, default=3000)
    ap.add_argument('--toe', choices=TOE_MODELS, default='actuated',
                    help='9-link toe model: actuated (free toe torque, the paper), passive '
                    '(one spring k, optimised), per-domain (k_n >= 0 per gait domain)')
    ap.add_argument('--guess', choices=('builtin', 'actuated-reference', 'passive-reference',
                                        'interpolation'),
                    default='builtin',
                    help='builtin: the shipped reference solution of the model and toe model '
                    '(else the actuated one; all made from the interpolation guess), scaled '
                    'to the subject; actuated- / passive-reference: that toe model\'s reference')
    ap.add_argument('--speed', type=float, default=0.0,
                    help='> 0: hold this mean walking speed [m/s] with the effort per metre, '
                    'step time and length free (reached by a speed ramp from the guess); '
                    "0: the paper's formulation")
    ap.add_argument('--sequence', default='paper',
                    help='9-link contact sequence: '
                    f"{', '.join(sequences_for('9link'))}")
    ap.add_argument('--json', help='save the solution here (and PATH.npz)')
    ap.add_argument('--plot', metavar='DIR', help='write PNG figures here')
    ap.add_argument('--quiet', action='store_true', help='no per-iteration progress')
    args = ap.parse_args(argv)
    try:
        params = Anthropometry.from_subject(args.height, args.mass, args.model)
        opts, speed = gait_options(SolveOptions(nodes_per_domain=args.nodes_per_domain,
                                                min_travel_m=args.min_travel,
                                                max_step_time_s=args.max_step_time,
                                                max_iter=args.max_iter, toe=args.toe),
                                   args.model, args.sequence, args.speed)
        pb = StepProblem(params, opts)
    except ValueError as exc:
        print(f'solve: error: {exc}', file=sys.stderr)
        return 2
    seed = None
    if args.guess == 'builtin':
        guess = builtin_guess(pb)
        seed = load_reference(args.model, args.toe) or load_reference(args.model)
    elif args.guess.endswith('-reference') and \
            load_reference(args.model, args.guess.split('-')[0]) is not None:
        toe = args.guess.split('-')[0]
        ref = load_reference(args.model, toe)
        start_from(pb, ref, dual=ref.toe_model == args.toe)
        guess, seed = f'{toe}-toe reference', ref
    else:
        pb.interpolation_guess()
        guess = 'interpolation'
    gait = f'{args.sequence} sequence, ' + (f'speed held at {speed:.3f} m/s' if speed
                                            else "the paper's formulation")
    print(f'{args.model} ({args.toe} toe, {gait}): initial guess {guess}; building the '
          f'IPOPT solver ...', flush=True)
    ready = pb.prepare(log=lambda s: print(s, flush=True))
    print(f'  solver ready in {ready:.1f} s (derivatives: {derivatives_note(pb)})', flush=True)

    def progress(it, cost, inf):
        if not args.quiet:
            print(f'  iter {it:4d}  cost {cost:.6g}  infeasibility {inf:.2e}', flush=True)

    if speed is None:
        traj, stats = pb.solve(progress)
    elif seed is None:
        print('solve: error: --speed needs a reference guess (not --guess interpolation)',
              file=sys.stderr)
        return 2
    else:
        traj, stats = solve_along_ramp(pb, seed, speed, progress)
    sol = StepSolution.from_problem(pb, traj, stats)
    s = sol.summary(pb.walker)
    print(f'\n{args.model} {args.height:.2f} m / {args.mass:.1f} kg: {s["ipopt_status"]} after '
          f'{s["iterations"]} iterations, {s["solve_time_s"]:.1f} s')
    print(f'{"model":<8}{"objective":>12}{"step length [m]":>17}{"speed [m/s]":>13}'
          f'{"step time [s]":>15}')
    print(f'{args.model:<8}{s["cost"]:>12.4g}{s["step_length_m"]:>17.3f}{s["speed_m_s"]:>13.3f}'
          f'{s["step_time_s"]:>15.3f}')
    print('bounds the optimum sits on: ' + (', '.join(s['active_bounds']) or 'none'))
    print(f'contact sequence: {sol.sequence} ({" -> ".join(sol.domain_names)})')
    print(f'{"domain":<10}{"t [s]":>16}{"toe stiffness [Nm/deg]":>26}')
    for d in s['domains']:
        k = d['stiffness_nm_per_deg']
        ks = 'n/a (no toe joint)' if args.model == '7link' else (
            'undefined (angle ~ 0)' if k is None else f'{k:.3f}')
        if args.toe != 'actuated':
            ks += ' (optimised)'
        print(f'{d["name"]:<10}{d["t_start_s"]:>7.3f} - {d["t_end_s"]:<6.3f}{ks:>26}')
    if s['toe_stiffness_nm_per_rad'] is not None and args.toe == 'passive':
        print(f'optimal passive spring k* = {s["toe_stiffness_nm_per_rad"][0] * DEG:.3f} '
              f'Nm/deg')
    if s['push_off_stiffness_nm_per_deg'] is not None:
        print(f'push-off stiffness: {s["push_off_stiffness_nm_per_deg"]:.3f} Nm/deg '
              f'({s["push_off_stiffness_nm_per_rad"]:.2f} N m/rad)')
    print(Verification.from_dict(sol.verification).report())
    if args.json:
        sol.save(args.json, pb.walker)
        print(f'wrote {args.json}')
    if args.plot:
        from .plots import plot_solution
        for path in plot_solution(sol, pb.walker, args.plot):
            print(f'wrote {path}')
    return 0 if s['converged'] and sol.verified else 1


if __name__ == '__main__':
    sys.exit(main())
