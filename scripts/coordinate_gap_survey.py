#!/usr/bin/env python3
"""Every angular coordinate's knot-to-knot forward-simulation gap, over the solutions the
project ships and computes: the evidence for the joint checks' limits in
``toe_opt.verification.checks.Limits`` (``shot_angle_rad``, ``shot_rate_rad_s``).

Usage: python scripts/coordinate_gap_survey.py [--spring-curve] [--solutions PATH ...]
       [--json OUT]   (after `source scripts/env.sh`)

Surveys the shipped references and the solution files under ``tests/fixtures``; with
``--spring-curve`` also the nominal J(k) curve (1.83 m / 80 kg, 3 starts, 2 processes: what
``scripts/main.sh`` computes), each grid point's best verified solve and the free-k optimum;
``--solutions``: solution files (``.json`` beside its ``.npz``) or folders searched for them,
e.g. ``~/.cache/toetune/study`` (the model study's cache) or the solve cache. Each solution is
verified by today's code; printed: its verdict, its worst angle [deg] and rate [rad/s] gaps
and where, and the worst over everything against the limits.
"""
from __future__ import annotations

import argparse
import glob
import json
import math
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _solution_files(paths) -> list[str]:
    """Solution JSON files among ``paths`` (files, or folders searched recursively)."""
    out = []
    for p in paths:
        cands = [p] if os.path.isfile(p) else sorted(
            glob.glob(os.path.join(p, '**', '*.json'), recursive=True))
        for c in cands:
            try:
                with open(c) as f:
                    doc = json.load(f)
            except (OSError, ValueError):
                continue
            if isinstance(doc, dict) and 'arrays' in doc and 'domains' in doc:
                out.append(c)
    return out


def _row(label: str, sol) -> dict:
    v = sol.verify()
    ang = v.check('forward simulation: joint angles')
    rate = v.check('forward simulation: joint rates')
    return {'solution': label, 'verified': v.verified,
            'failed': [c.name for c in v.checks if not c.passed],
            'nodes': [int(q.shape[1]) for q in sol.traj.q],
            'angle_gap_rad': ang.value, 'angle_where': ang.where,
            'rate_gap_rad_s': rate.value, 'rate_where': rate.where}


def _print(r: dict) -> None:
    mark = 'verified' if r['verified'] else 'NOT verified (' + ', '.join(r['failed']) + ')'
    print(f"{r['solution']:<44} {math.degrees(r['angle_gap_rad']):6.2f} deg "
          f"({r['angle_where']})  {r['rate_gap_rad_s']:6.3f} rad/s ({r['rate_where']})  {mark}",
          flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--spring-curve', action='store_true',
                    help="also the nominal spring curve (what main.sh computes)")
    ap.add_argument('--solutions', nargs='*', default=[], metavar='PATH')
    ap.add_argument('--json', metavar='OUT')
    args = ap.parse_args(argv)
    from toe_opt.machine import cpu_name
    from toe_opt.solutions.solution import StepSolution
    from toe_opt.verification.checks import Limits
    machine = f'{os.cpu_count()} cores, {cpu_name()}'
    print(f'machine: {machine}')
    lim = Limits()
    print(f'limits: angle {lim.shot_angle_rad} rad ({math.degrees(lim.shot_angle_rad):.1f} deg), '
          f'rate {lim.shot_rate_rad_s} rad/s')
    rows = []
    shipped = _solution_files([os.path.join(ROOT, 'ros_ws', 'src', 'toe_opt', 'toe_opt', 'data',
                                            'reference'), os.path.join(ROOT, 'tests', 'fixtures')])
    for path in shipped + _solution_files(args.solutions):
        r = _row(os.path.relpath(path, ROOT) if path.startswith(ROOT) else path,
                 StepSolution.load(path))
        rows.append(r)
        _print(r)
    if args.spring_curve:
        from toe_opt.model.anthropometry import Anthropometry
        from toe_opt.model.stiffness import DEG
        from toe_opt.tuning.spring_curve import compute_curve
        curve = compute_curve(Anthropometry.from_subject(1.83, 80.0, '9link'), workers=2,
                              log=lambda line: print(line, flush=True))
        print(f'spring curve: {curve.wall_time_s:.1f} s')
        sols = [(f'spring curve {p.k_nm_per_deg:.4g} Nm/deg', p.best) for p in curve.points]
        opt = curve.optimum
        if opt is not None and opt.solution is not None:
            sols.append((f'spring curve k* {opt.k_nm_per_rad * DEG:.4g} Nm/deg', opt.solution))
        for label, sol in sols:
            if sol is None:
                print(f'{label:<44} no verified solve')
                rows.append({'solution': label, 'verified': False, 'failed': ['no solve']})
                continue
            r = _row(label, sol)
            rows.append(r)
            _print(r)
    done = [r for r in rows if 'angle_gap_rad' in r]
    wa = max(done, key=lambda r: r['angle_gap_rad'])
    wr = max(done, key=lambda r: r['rate_gap_rad_s'])
    print(f"worst angle gap {math.degrees(wa['angle_gap_rad']):.2f} deg ({wa['solution']}: "
          f"{wa['angle_where']}), {lim.shot_angle_rad / wa['angle_gap_rad']:.1f}x under the limit")
    print(f"worst rate gap {wr['rate_gap_rad_s']:.3f} rad/s ({wr['solution']}: "
          f"{wr['rate_where']}), {lim.shot_rate_rad_s / wr['rate_gap_rad_s']:.1f}x under the limit")
    if args.json:
        with open(args.json, 'w') as f:
            json.dump({'machine': machine, 'rows': rows}, f, indent=1)
    return 0


if __name__ == '__main__':
    sys.exit(main())
