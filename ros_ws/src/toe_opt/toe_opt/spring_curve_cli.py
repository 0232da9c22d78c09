"""``ros2 run toe_opt spring_curve``: which passive toe spring, and how much it matters.

Computes J(k), the optimal effort of a step with a passive toe spring of stiffness k, on a
grid (default 0 ... 5 Nm/deg and the locked toe; the study's five springs always included),
each point from several starts (see toe_opt.tuning.spring_curve), then the free-k optimum k*, the
nearest tested spring and the model's predictions for the five tested springs. With
``--study DIR`` (the study's published data) the predicted trends are compared with the
experiment (Spearman rho per quantity and group).

With ``--subjects XLSX`` (the study's survey) it runs, for every subject's height and mass,
the curve over the five tested springs (and the ``--stiffness`` grid when one is given) and
k*: the full multi-start curve for the subject nearest the reference body, every other
subject warm from a similar body's solutions (``--subject-starts full``: every subject's own
multi-start curve; see toe_opt.tuning.subject_chain). It recommends the tested spring
nearest to k* (the curve's lowest tested spring when k* is not verified or does not agree
with the curve), and reports how often that is the subject's highest-rated condition,
against the rate a random pick would reach.

Exit status: 0 when every point and k* are converged and verified and k* agrees with the
curve; 1 otherwise (the JSON says what failed); 2 on bad arguments or unreadable data.
"""
from __future__ import annotations

import argparse
import math
import os
import sys

from .model.anthropometry import Anthropometry
from .errors import ToeOptError
from .model.gait_domains import domains_for
from .plots import plot_spring_curve
from .solutions.solution_cache import write_json_atomic
from .tuning.spring_curve import (DEFAULT_GRID_NM_PER_DEG, MAX_ITER, TESTED_NM_PER_DEG,
                                  compute_curve, curve_json, predictions)
from .collocation.transcription import SolveOptions


def _grid(text: str) -> list[float]:
    out = []
    for tok in text.replace(',', ' ').split():
        v = math.inf if tok.lower() in ('inf', 'locked') else float(tok)
        if not (v >= 0):
            raise argparse.ArgumentTypeError(f'stiffness {tok!r} must be >= 0 or inf')
        out.append(v)
    if not out:
        raise argparse.ArgumentTypeError('empty stiffness list')
    return out


def _ids(text: str) -> list[int]:
    try:
        out = [int(tok) for tok in text.replace(',', ' ').split()]
    except ValueError:
        raise argparse.ArgumentTypeError(f'subject numbers {text!r}: integers, e.g. "8,3,12"')
    if not out:
        raise argparse.ArgumentTypeError('empty subject list')
    return out


def _domain_times(items) -> dict:
    out = {}
    for it in items:
        name, sep, val = it.partition('=')
        if not sep:
            raise ValueError(f'--min-domain-time {it!r}: expected DOMAIN=SECONDS')
        v = float(val)
        if not (math.isfinite(v) and 0 < v < 1):
            raise ValueError(f'--min-domain-time {it!r}: seconds in (0, 1)')
        names = [d.name for d in domains_for('9link')]
        if name.strip() not in names:
            raise ValueError(f'--min-domain-time: unknown domain {name!r} (one of {names})')
        out[name.strip()] = v
    return out


def add_comparison(doc: dict, study, study_dir: str) -> None:
    """Fill ``doc['experiment_comparison']`` from the study's data (toe_study)."""
    from toe_study.model_comparison import compare
    doc['experiment_comparison'] = compare(predictions(doc), study, study_dir)


def print_report(doc: dict, file=sys.stdout) -> None:
    p = lambda *a: print(*a, file=file)   # noqa: E731
    p(f'{"k [Nm/deg]":>10} {"cost":>8} {"starts":>7} {"heel-off %":>10} {"stance %":>9} '
      f'{"stance s":>8} {"L [m]":>6} {"v [m/s]":>7} {"toe peak deg":>12}  status')
    f = lambda v, nd=3: '-' if v is None else f'{v:.{nd}f}'   # noqa: E731
    for q in doc['points']:
        st = 'verified' if q['verified'] else ('NOT verified' if q['converged'] else 'failed')
        p(f'{q["k_nm_per_deg"]!s:>10} {f(q["cost"], 4):>8} {q["agreeing_starts"]:>3}/'
          f'{q["starts"]:<3} {f(q["heel_off_pct_gait_cycle"], 1):>10} '
          f'{f(q["stance_pct_gait_cycle"], 1):>9} {f(q["stance_time_s"]):>8} '
          f'{f(q["step_length_m"]):>6} {f(q["speed_m_s"]):>7} {f(q["peak_toe_angle_deg"], 1):>12}'
          f'  {st}')
    o = doc['optimum']
    p(f'k* = {f(o["k_nm_per_deg"])} Nm/deg ({f(o["k_nm_per_rad"], 1)} N m/rad), cost '
      f'{f(o["cost"], 4)}, {"verified" if o["verified"] else "NOT verified"}; {o["note"]}')
    if doc.get('nearest_tested_spring_nm_per_deg') is not None:
        p(f'tested spring nearest to k*: {doc["nearest_tested_spring_nm_per_deg"]} Nm/deg')
    if doc.get('best_tested_spring'):
        b = doc['best_tested_spring']
        p(f'tested condition of lowest effort: {b["k_nm_per_deg"]} Nm/deg (cost {f(b["cost"], 4)})')
    if doc.get('curve_argmin'):
        a = doc['curve_argmin']
        p(f'curve argmin: {a["k_nm_per_deg"]} Nm/deg (cost {f(a["cost"], 4)})')
    if doc.get('locked_vs_spring'):
        p('note: ' + doc['locked_vs_spring'])
    for r in doc.get('experiment_comparison') or []:
        mr, er = r['model_rho'], r['experiment_rho']
        p(f'  {r["quantity"]:<24} {r["group"]:<8} model rho {f(mr, 2):>5}  experiment rho '
          f'{f(er, 2):>5}  {"agree" if r["agree"] else "differ"}  {r["note"]}')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='spring_curve', description=__doc__.splitlines()[0])
    ap.add_argument('--model', choices=('9link',), default='9link',
                    help='walker model (the toe spring needs toe joints)')
    ap.add_argument('--height', type=float, default=1.83, help='body height [m]')
    ap.add_argument('--mass', type=float, default=80.0, help='body mass [kg]')
    ap.add_argument('--stiffness', type=_grid, metavar='LIST', default=None,
                    help='grid in Nm/deg, e.g. "0,0.56,0.98,1.4,inf" (the five tested springs '
                    'are always added; default 0 ... 5 and inf, with --subjects the five '
                    'tested springs only)')
    ap.add_argument('--starts', type=int, default=3,
                    help='starts per point: 1 continuation up, 2 + continuation down, '
                    '3 + shipped reference, 4 + generic interpolation guess (slow)')
    ap.add_argument('--nodes-per-domain', type=int, default=11)
    ap.add_argument('--min-domain-time', action='append', default=[], metavar='DOMAIN=S',
                    help='a formulation option: minimum duration of one domain [s], e.g. '
                    'RHO_LHS=0.1 (default: 0.02 s for every domain)')
    ap.add_argument('--study', metavar='DIR', help='study data directory: compare the '
                    'predicted trends with the experiment')
    ap.add_argument('--subjects', metavar='XLSX', help="the study's survey: tune every "
                    'subject and compare with their preferred condition')
    ap.add_argument('--subject-ids', type=_ids, metavar='LIST',
                    help='with --subjects: only these subject numbers, e.g. "8,3,12"')
    ap.add_argument('--workers', type=int, default=min(2, os.cpu_count() or 1),
                    help='solver processes (one curve: its independent pieces; --subjects: '
                         'the two chains, or one subject each with --subject-starts full); '
                         'default min(2, cores)')
    ap.add_argument('--subject-starts', choices=('neighbour', 'full'), default='neighbour',
                    help="with --subjects: 'neighbour' solves the full multi-start curve for "
                    'the subject nearest the reference body and starts every other subject '
                    "from a similar body's solution at the same spring (fast); 'full' "
                    "solves every subject's own multi-start curve (about 5x slower)")
    ap.add_argument('--json', metavar='OUT', help='write the curve here')
    ap.add_argument('--plot', metavar='DIR', help='write spring_curve.png here (with --subjects: '
                    'spring_curve_subjects.png)')
    args = ap.parse_args(argv)
    if args.subjects:
        from .spring_curve_subjects import subjects_main
        return subjects_main(args)
    if args.stiffness is None:
        args.stiffness = list(DEFAULT_GRID_NM_PER_DEG)
    try:
        params = Anthropometry.from_subject(args.height, args.mass, args.model)
        opts = SolveOptions(nodes_per_domain=args.nodes_per_domain, toe='passive',
                            max_iter=MAX_ITER,
                            min_domain_times=_domain_times(args.min_domain_time))
        if not 1 <= args.starts <= 4:
            raise ValueError('--starts must be 1..4')
        study = None
        if args.study:                          # read it before hours of solving
            from toe_study.study_data import load_study
            study = load_study(args.study)
        print(f'spring curve {args.model} {args.height:.2f} m / {args.mass:.1f} kg: '
              f'{len(set(args.stiffness) | set(TESTED_NM_PER_DEG))} stiffnesses x '
              f'{args.starts} starts', flush=True)
        curve = compute_curve(params, args.stiffness, args.starts, opts,
                              log=lambda s: print(s, flush=True), workers=max(1, args.workers))
        doc = curve_json(curve)
        doc['experiment_comparison'] = None
        if study is not None:
            add_comparison(doc, study, args.study)
    except (ValueError, OSError, ToeOptError) as exc:
        print(f'spring_curve: error: {exc}', file=sys.stderr)
        return 2
    print_report(doc)
    print(f'wall time {doc["wall_time_s"]:.1f} s')
    if not write_outputs(doc, args.json, args.plot, plot_spring_curve):
        return 2
    ok = all(q['verified'] for q in doc['points']) and doc['optimum']['verified'] \
        and doc['optimum']['agrees_with_curve']
    if not ok:
        print('spring_curve: not every point converged and verified, or k* disagrees with '
              'the curve (see above)', file=sys.stderr)
    return 0 if ok else 1


def write_outputs(doc: dict, json_path: str | None, plot_dir: str | None, plot) -> bool:
    """Write ``doc`` to ``json_path`` (atomically) and ``plot(doc, plot_dir)``'s figure, each
    when given, printing the paths; False after a one-line error when either fails."""
    try:
        if json_path:
            write_json_atomic(json_path, doc)
            print(f'wrote {json_path}')
        if plot_dir:
            print(f'wrote {plot(doc, plot_dir)}')
    except OSError as exc:
        print(f'spring_curve: error: {exc}', file=sys.stderr)
        return False
    return True


if __name__ == '__main__':
    sys.exit(main())
