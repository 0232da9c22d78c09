"""``ros2 run toe_opt sweep``: height/mass sensitivity sweep and per-subject tuning on Dask.

Examples::

    sweep --heights 1.62:1.83:0.02 --masses 75:85:1 --json out/sweep.json --plots out/
    sweep --subjects "../shared/data/toe_experiment/01. Preference.xlsx" --json out/subj.json
    sweep --scheduler tcp://lab-cluster:8786 ...      # an existing Dask cluster

Without ``--scheduler`` a LocalCluster with one single-threaded worker process per core
(``--workers``) runs the points. Exit status 0 when every point converged and passed verification, 1 otherwise.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import asdict

from .plots import plot_sweep
from .tuning.sweep import parse_range, run_sweep, to_json
from .collocation.transcription import SolveOptions


def _subjects(path: str):
    """(label, height, mass, preference scores by condition) of the study's subjects."""
    from toe_study.study_data import load_preferences
    subj, pref = load_preferences(path)
    out = []
    for _, r in subj.iterrows():
        scores = {str(c): int(s) for c, s in
                  pref[pref['subject'] == r['subject']][['condition', 'score']].values}
        out.append((f'S{int(r["subject"])}', float(r['height_m']), float(r['mass_kg']), scores))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='sweep', description=__doc__.splitlines()[0])
    ap.add_argument('--model', choices=('7link', '9link'), default='9link')
    ap.add_argument('--heights', default='', help="e.g. 1.62:1.83:0.02 (at 80 kg)")
    ap.add_argument('--masses', default='', help="e.g. 75:85:1 (at 1.83 m)")
    ap.add_argument('--subjects', help='study preference xlsx: tune every subject in it')
    ap.add_argument('--nodes-per-domain', type=int, default=11)
    ap.add_argument('--max-iter', type=int, default=3000)
    ap.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    ap.add_argument('--scheduler', help='address of an existing Dask scheduler')
    ap.add_argument('--json', help='write the results here')
    ap.add_argument('--plots', metavar='DIR', help='write PNG figures here')
    args = ap.parse_args(argv)
    try:
        heights = parse_range(args.heights) if args.heights else []
        masses = parse_range(args.masses) if args.masses else []
        subjects = _subjects(args.subjects) if args.subjects else []
    except (ValueError, OSError) as exc:
        print(f'sweep: error: {exc}', file=sys.stderr)
        return 2
    options = asdict(SolveOptions(nodes_per_domain=args.nodes_per_domain,
                                  max_iter=args.max_iter))
    from dask.distributed import Client, LocalCluster
    cluster = None
    if args.scheduler:
        client = Client(args.scheduler)
    else:
        cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    n_workers = len(client.scheduler_info()['workers'])
    print(f'sweep: {args.model}, {len(heights)} heights, {len(masses)} masses, '
          f'{len(subjects)} subjects on {n_workers} Dask workers', flush=True)
    t0 = time.perf_counter()
    try:
        results = run_sweep(args.model, heights, masses, options, client,
                            [(n, h, m) for n, h, m, _ in subjects],
                            lambda k, n: print(f'  {k}/{n} points done', flush=True))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    wall = time.perf_counter() - t0
    doc = to_json(results, args.model, options, wall, n_workers)
    doc['subjects'] = {n: {'height_m': h, 'mass_kg': m, 'preference': sc}
                       for n, h, m, sc in subjects}
    print(f'\n{"height":>7}{"mass":>7}  {"status":<26}{"it":>5}{"time":>7}{"cost":>9}'
          f'{"L [m]":>7}{"v [m/s]":>8}{"k_po [Nm/deg]":>14}  verified  role')
    for r in results:
        k = '-' if r.push_off_nm_per_deg is None else f'{r.push_off_nm_per_deg:.3f}'
        print(f'{r.height_m:>7.3f}{r.mass_kg:>7.1f}  {r.status:<26}{r.iterations:>5}'
              f'{r.solve_time_s:>7.1f}{r.cost:>9.4f}{r.step_length_m:>7.3f}{r.speed_m_s:>8.3f}'
              f'{k:>14}  {"yes" if r.verified else "NO":<8}  {r.role} {r.label}')
    if subjects:
        from .tuning.spring_catalogue import default_springs_path, load_springs, recommend_spring
        from .model.stiffness import DEG
        springs = load_springs(default_springs_path())
        print(f'\n{"subject":<8}{"k_po [Nm/deg]":>14}  {"spring":<7}preference (1-5) by condition')
        for r in results:
            if r.role != 'subject':
                continue
            info = doc['subjects'][r.label]
            sp = recommend_spring(springs, (r.push_off_nm_per_deg or float('nan')) / DEG) \
                if r.converged and r.verified else None
            info['push_off_nm_per_deg'] = r.push_off_nm_per_deg \
                if r.converged and r.verified else None
            info['recommended_spring'] = sp.name if sp else None
            pref = ' '.join(f'{c}:{v}' for c, v in info['preference'].items())
            k = '-' if info['push_off_nm_per_deg'] is None else f'{r.push_off_nm_per_deg:.3f}'
            print(f'{r.label:<8}{k:>14}  {info["recommended_spring"] or "-":<7}{pref}')
    print(f'\n{doc["n_converged"]}/{doc["n_points"]} converged, {doc["n_verified"]} of them '
          f'verified; wall time {wall:.1f} s')
    for axis in ('height', 'mass'):
        s = doc['sensitivity'][axis]
        if s:
            print(f'sensitivity to {axis}: ' + ', '.join(
                f'{k} {v:.3f}' if v is not None else f'{k} n/a' for k, v in s.items()))
    print('paper (height): cost 0.36, step length 0.51, speed 0.73')
    if args.json:
        from .solutions.solution_cache import write_json_atomic
        write_json_atomic(args.json, doc)
        print(f'wrote {args.json}')
    if args.plots:
        for p in plot_sweep(doc, args.plots):
            print(f'wrote {p}')
    return 0 if doc['n_verified'] == doc['n_points'] else 1


if __name__ == '__main__':
    sys.exit(main())
