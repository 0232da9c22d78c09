#!/usr/bin/env python3
"""Optimizer benchmark, before and after in one run on one machine (issue: fast enough to explore).

For each derivative path (``--paths``: ``casadi`` = CasADi differentiates the whole
SX-expanded NLP, the code before the change; ``blocks`` = per-point and per-interval
derivatives with the disk cache) it prints

- solver set-up in a *new process*: StepProblem (the NLP graph) + solver, with a cold and a
  warm disk cache (the casadi path has no cache: every process builds);
- one 9-link solve for 1.70 m / 65 kg from the built-in guess: iterations, seconds, seconds
  per IPOPT iteration, cost and the verification verdict;
- the nominal 1.83 m / 80 kg re-solve and a 7-link solve for 1.70 m / 65 kg;
- for ``blocks``, the same 9-link and 7-link solves with the derivatives as compiled C
  (:mod:`toe_opt.collocation.compiled_derivatives`): the first process starts the
  background compile and solves interpreted, the next one loads the libraries;

then compares the two paths' costs (same local optimum: within 1e-4 relative) and verdicts.
``--spring-curve`` also times the 12-point, 3-start J(k) curve (blocks path) in one and in two
solver processes (``--curve-workers``), interpreted and compiled (``--curve-code``; the
compiled run first compiles its two structures in the user's solver cache), and compares
every point with the curve in tests/fixtures/spring_curve_nominal.json (made before the
change).
``--subjects`` times the 20-subject curve (``spring_curve --subjects``: each study subject's
J(k) at the five tested springs and k*) with 1 and with 2 solver processes
(``--subject-workers``) for each ``--subject-starts`` (``neighbour``: the pivot subject's
3-start curve, the others warm from a similar body; ``full``: every subject's own 3-start
curve, the code before) and compares every point's cost and verdict across the runs and with
``--subjects-before`` (default tests/fixtures/subject_springs_full.json, the ``full`` run of
commit dd8f5d2; ``--subjects-save`` writes a new one).
``--side-by-side N`` runs the spring curve's reference starts interpreted and compiled in two
processes at once, N times: run one after the other, this VM's drift between runs (the same
solves 142-168 s apart on one night) is larger than the difference.
The CPU model and core count are printed first. Run with the workspace sourced.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)


def child(path: str, model: str, height: float, mass: float) -> None:
    """In a new process: set up, solve from the built-in guess, verify; print one JSON line."""
    t0 = time.perf_counter()
    from toe_opt.collocation.transcription import SolveOptions, StepProblem
    from toe_opt.model.anthropometry import Anthropometry
    from toe_opt.solutions.reference import builtin_guess
    from toe_opt.solutions.solution import StepSolution
    t_import = time.perf_counter() - t0
    t1 = time.perf_counter()
    pb = StepProblem(Anthropometry.from_subject(1.83, 80.0, model),
                     SolveOptions(derivatives=path))
    t_graph = time.perf_counter() - t1
    pb.set_subject(Anthropometry.from_subject(height, mass, model))
    builtin_guess(pb)
    t_solver = pb.prepare()
    traj, st = pb.solve()
    sol = StepSolution.from_problem(pb, traj, st)
    print(json.dumps({'import_s': t_import, 'graph_s': t_graph, 'solver_s': t_solver,
                      'derivatives_from': pb.derivatives_from,
                      'code': getattr(pb, 'derivatives_code', 'off'), 'status': st['status'],
                      'iterations': st['iterations'], 'solve_s': st['solve_time_s'],
                      'cost': st['cost'], 'verified': bool(sol.verified),
                      'nx': pb.opti.nx, 'ng': pb.opti.ng}))


SIDE_BY_SIDE_K = (3.0, 0.98, 1.4, 2.0)      # Nm/deg: spring-curve reference starts, twice


def compile_setting(code: str) -> str:
    """TOETUNE_COMPILE for the derivatives ``code`` ('compiled' or 'interpreted')."""
    return 'on' if code == 'compiled' else 'off'


def pair_child(code: str) -> None:
    """In a new process: the spring curve's reference starts at SIDE_BY_SIDE_K, twice, with
    the derivatives interpreted or compiled (the user's solver cache); one JSON line."""
    os.environ['TOETUNE_COMPILE'] = compile_setting(code)
    from toe_opt.model.anthropometry import Anthropometry
    from toe_opt.model.stiffness import DEG
    from toe_opt.tuning.curve_solves import Runner
    from toe_opt.tuning.spring_curve import MAX_ITER
    from toe_opt.collocation.transcription import SolveOptions
    run = Runner(Anthropometry.from_subject(1.83, 80.0, '9link'),
                 SolveOptions(max_iter=MAX_ITER, toe='passive'), lambda s: None)
    rows = []
    for k in SIDE_BY_SIDE_K * 2:
        st, _ = run.solve(k / DEG, 'reference', run.ref)
        rows.append((st.iterations, st.solve_time_s, st.cost, st.verified))
    print(json.dumps({'code': run.pb.derivatives_code, 'rows': rows}))


def side_by_side(rounds: int) -> None:
    """Interpreted and compiled derivatives in two processes at once (each on its own core:
    the same machine state for both, which runs one after the other on a shared VM lack)."""
    curve_problems_compiled()
    print(f'\nside by side, {rounds} round(s): the spring curve\'s reference starts at '
          f'{", ".join(map(str, SIDE_BY_SIDE_K))} Nm/deg, twice, in two processes at once',
          flush=True)
    for r in range(rounds):
        procs = {code: subprocess.Popen([sys.executable, __file__, '--pair-child', code],
                                        stdout=subprocess.PIPE, text=True)
                 for code in ('interpreted', 'compiled')}
        out = {code: json.loads(p.communicate()[0].strip().splitlines()[-1])
               for code, p in procs.items()}
        for code, d in out.items():
            it = sum(row[0] for row in d['rows'])
            sec = sum(row[1] for row in d['rows'])
            print(f'  round {r + 1} {code:<12} ({d["code"]:<8}) {it} iterations {sec:6.1f} s '
                  f'{sec / it * 1e3:5.1f} ms/it; all verified {all(row[3] for row in d["rows"])}',
                  flush=True)
        same = [a[:1] + a[2:] == b[:1] + b[2:] for a, b in zip(out['interpreted']['rows'],
                                                                out['compiled']['rows'])]
        print(f'  round {r + 1}: the same iterations, costs and verdicts (bitwise): {all(same)}',
              flush=True)


def run_child(path: str, model: str, height: float, mass: float, cache: str,
              compile_c: bool = False) -> dict:
    env = dict(os.environ, TOETUNE_SOLVER_CACHE=cache,
               TOETUNE_COMPILE=compile_setting('compiled' if compile_c else 'interpreted'))
    out = subprocess.run([sys.executable, __file__, '--child', path, model, str(height),
                          str(mass)], capture_output=True, text=True, env=env)
    if out.returncode != 0:
        raise SystemExit(f'child failed: {out.stderr.strip().splitlines()[-1:]}')
    return json.loads(out.stdout.strip().splitlines()[-1])


def show(label: str, r: dict) -> None:
    per_it = r['solve_s'] / max(r['iterations'], 1)
    print(f'  {label:<34} set-up {r["graph_s"]:5.1f} s graph + {r["solver_s"]:5.1f} s solver '
          f'({r["derivatives_from"]:<10}, {r.get("code", "off"):<9}) | '
          f'{r["iterations"]:4d} it {r["solve_s"]:6.2f} s '
          f'({per_it * 1e3:4.0f} ms/it)  cost {r["cost"]:.6f}  verified {r["verified"]}',
          flush=True)


_SHOWN: set = set()                  # manifests already reported
_STARTED = time.time()


def wait_for_compiles(cache: str | None = None, timeout_s: float = 900.0) -> None:
    """Until no background compile of the derivatives runs in ``cache`` (default: the
    user's solver cache); prints the compile times of the libraries made since this
    benchmark started."""
    import glob
    from toe_opt.collocation.solver_cache import cache_dir
    folder = cache or cache_dir()
    t0 = time.monotonic()
    while glob.glob(os.path.join(folder, '*.lock')) and time.monotonic() - t0 < timeout_s:
        time.sleep(1.0)
    for m in sorted(glob.glob(os.path.join(folder, 'step-*-c-*', 'manifest.json')),
                    key=os.path.getmtime):
        if m in _SHOWN or os.path.getmtime(m) < _STARTED:
            continue
        _SHOWN.add(m)
        with open(m) as f:
            print(f'  compiled C of {os.path.basename(os.path.dirname(m))[5:17]}...: '
                  f'{json.load(f)["seconds"]} s in the background', flush=True)


def curve_problems_compiled() -> None:
    """Compile the spring curve's two NLP structures (9-link passive toe, 7-link) in the
    user's solver cache, if not yet, and wait for them."""
    from toe_opt.collocation.transcription import SolveOptions, StepProblem
    from toe_opt.model.anthropometry import Anthropometry
    from toe_opt.tuning.spring_curve import MAX_ITER
    for model, toe in (('9link', 'passive'), ('7link', 'actuated')):
        StepProblem(Anthropometry.from_subject(1.83, 80.0, model),
                    SolveOptions(max_iter=MAX_ITER, toe=toe)).derivative_functions()
    wait_for_compiles()


def spring_curve_check(workers: int, code: str = 'interpreted') -> None:
    from toe_opt.collocation import ipopt_solver
    from toe_opt.model.anthropometry import Anthropometry
    from toe_opt.tuning.spring_curve import DEFAULT_GRID_NM_PER_DEG, compute_curve, curve_json
    os.environ['TOETUNE_COMPILE'] = compile_setting(code)
    ipopt_solver.forget_solvers()            # every run builds (or loads) its own solvers
    if code == 'compiled':
        curve_problems_compiled()
    t0 = time.perf_counter()
    curve = compute_curve(Anthropometry.from_subject(1.83, 80.0, '9link'),
                          DEFAULT_GRID_NM_PER_DEG, 3, log=lambda s: None, workers=workers)
    wall = time.perf_counter() - t0
    doc = curve_json(curve)
    with open(os.path.join(REPO, 'tests', 'fixtures', 'spring_curve_nominal.json')) as f:
        before = {str(p['k_nm_per_deg']): p for p in json.load(f)['points']}
    print(f'\nspring curve, 12 points x 3 starts (blocks, {code}), {workers} solver '
          f'process(es): wall '
          f'{wall:.0f} s (target <= 90 s); free k* {doc["optimum"]["k_nm_per_deg"]:.4f} '
          f'Nm/deg, cost {doc["optimum"]["cost"]:.6f}, verified {doc["optimum"]["verified"]}')
    print(f'  {"k [Nm/deg]":<11}{"before: cost":>14}{"verified":>10}{"after: cost":>14}'
          f'{"verified":>10}  same optimum')
    for p in doc['points']:
        b = before.get(str(p['k_nm_per_deg']), {})
        cb, ca_ = b.get('cost'), p.get('cost')
        same = (cb is None and ca_ is None) or (cb is not None and ca_ is not None and
                                                abs(ca_ - cb) <= 1e-4 * abs(cb))
        fmt = (lambda c: f'{c:14.6f}' if c is not None and math.isfinite(c) else f'{"-":>14}')
        print(f'  {str(p["k_nm_per_deg"]):<11}{fmt(cb)}{str(b.get("verified")):>10}'
              f'{fmt(ca_)}{str(p["verified"]):>10}  {same}')


SUBJECTS_BEFORE = os.path.join(REPO, 'tests', 'fixtures', 'subject_springs_full.json')
SUBJECTS_XLSX = os.path.join(REPO, '..', 'shared', 'data', 'toe_experiment', '01. Preference.xlsx')


def _subject_points(doc: dict) -> dict:
    """(subject, k label) -> (cost, verified) of a ``spring_curve --subjects`` JSON (k* as
    'k*'; cost None where no start verified)."""
    out = {}
    for row in doc['subjects']:
        for p in row['points']:
            out[(row['subject'], str(p['k_nm_per_deg']))] = (p.get('cost'), bool(p['verified']))
        o = row['optimum']
        out[(row['subject'], 'k*')] = (o.get('cost'), bool(o.get('verified')))
    return out


def subject_curve_check(xlsx: str, workers: list[int], before_path: str | None,
                        keep: str | None, starts_modes=('neighbour',)) -> None:
    """The 20-subject curve (``spring_curve --subjects``: the five tested springs and k* per
    subject) with each start mode and worker count; every point compared across the runs."""
    runs = []
    for mode, n in [(m, n) for m in starts_modes for n in workers]:
        out = os.path.join(tempfile.mkdtemp(prefix='toetune-subjects-'), 'subjects.json')
        t0 = time.perf_counter()
        r = subprocess.run([os.path.join(HERE, 'run'), 'toe_opt', 'spring_curve', '--subjects',
                            xlsx, '--workers', str(n), '--subject-starts', mode, '--json', out],
                           capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if not os.path.exists(out):
            raise SystemExit(f'spring_curve failed: '
                             f'{(r.stderr or r.stdout).strip().splitlines()[-1:]}')
        with open(out) as f:
            doc = json.load(f)
        pts = _subject_points(doc)
        print(f'\n20-subject curve (spring_curve --subjects --subject-starts {mode}), {n} '
              f'worker(s): wall {wall:.0f} s with process start (target <= 600 s); '
              f'{len(doc["subjects"])} subjects, {sum(v[1] for v in pts.values())} of '
              f'{len(pts)} points verified', flush=True)
        runs.append((f'{mode}, {n} worker(s)', pts))
        if keep and len(runs) == 1:
            with open(keep, 'w') as f:
                json.dump(doc, f, indent=1)
    if before_path and os.path.exists(before_path):
        with open(before_path) as f:
            runs.insert(0, ('before', _subject_points(json.load(f))))
    if len(runs) < 2:
        return
    ref_name, ref = runs[0]
    for name, pts in runs[1:]:
        same = [k for k in ref if k in pts and _same(ref[k], pts[k])]
        diff = [k for k in ref if k in pts and k not in same]
        print(f'  {name} against {ref_name}: {len(same)} of {len(ref)} points the same optimum '
              f'(cost within 1e-4 relative) and verdict' +
              (f'; differ: {", ".join(f"S{s} {k}" for s, k in diff[:8])}' if diff else ''))
        if diff:
            print('    of those: ' + ', '.join(f'{v} {how}' for how, v in
                                             _differences(ref, pts, diff).items() if v))


def _differences(ref: dict, pts: dict, keys) -> dict:
    """How the points that differ differ: a verdict gained or lost, or (both verified) a
    lower or higher cost in the second run."""
    out = {'verified only in the second': 0, 'verified only in the first': 0,
           'lower cost in the second': 0, 'higher cost in the second': 0}
    for k in keys:
        (ca_, va), (cb, vb) = ref[k], pts[k]
        if va != vb:
            out['verified only in the second' if vb else 'verified only in the first'] += 1
        elif va:
            out['lower cost in the second' if cb < ca_ else 'higher cost in the second'] += 1
    return out


def _same(a, b) -> bool:
    (ca_, va), (cb, vb) = a, b
    if va != vb:
        return False
    if ca_ is None or cb is None:
        return ca_ is None and cb is None
    return abs(ca_ - cb) <= 1e-4 * abs(ca_)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--paths', nargs='+', default=['casadi', 'blocks'],
                    choices=['casadi', 'blocks'])
    ap.add_argument('--spring-curve', action='store_true')
    ap.add_argument('--curve-workers', nargs='+', type=int, default=[1, 2],
                    help='solver processes of the spring-curve runs (the CLI uses 2 on 2 cores)')
    ap.add_argument('--curve-code', nargs='+', default=['interpreted', 'compiled'],
                    choices=['interpreted', 'compiled'],
                    help='derivatives of the spring-curve runs: CasADi\'s interpreter or the '
                         'compiled C (collocation/compiled_derivatives)')
    ap.add_argument('--subjects', nargs='?', const=SUBJECTS_XLSX, metavar='XLSX',
                    help='also time the 20-subject curve (default: the study\'s preference file)')
    ap.add_argument('--subject-workers', nargs='+', type=int, default=[1, 2])
    ap.add_argument('--subject-starts', nargs='+', default=['neighbour'],
                    choices=['neighbour', 'full'])
    ap.add_argument('--subjects-before', default=SUBJECTS_BEFORE,
                    help='spring_curve --subjects JSON to compare every point with')
    ap.add_argument('--subjects-save', metavar='JSON',
                    help='write the first subject run\'s sweep JSON here (a new "before")')
    ap.add_argument('--skip-solves', action='store_true',
                    help='skip the set-up and single-solve rows')
    ap.add_argument('--side-by-side', type=int, default=0, metavar='ROUNDS',
                    help='also run interpreted and compiled derivatives in two processes at '
                         'once, ROUNDS times (the comparison that survives the VM\'s drift)')
    ap.add_argument('--child', nargs=4, help=argparse.SUPPRESS)
    ap.add_argument('--pair-child', help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.pair_child:
        pair_child(args.pair_child)
        return 0
    if args.child:
        path, model, h, m = args.child
        child(path, model, float(h), float(m))
        return 0
    from toe_opt.machine import cpu_name
    print(f'machine: {os.cpu_count()} cores, {cpu_name()}; casadi derivative paths '
          f'{args.paths}', flush=True)
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for path in ([] if args.skip_solves else args.paths):
            print(f'\n{path}:', flush=True)
            cache = os.path.join(tmp, path)
            rows = [('9link 1.70/65, cold cache', '9link', 1.70, 65.0),
                    ('9link 1.70/65, warm cache', '9link', 1.70, 65.0),
                    ('9link 1.83/80, warm cache', '9link', 1.83, 80.0),
                    ('7link 1.70/65', '7link', 1.70, 65.0),
                    ('7link 1.70/65, warm cache', '7link', 1.70, 65.0)]
            if path == 'casadi':                       # no cache: one of each
                rows = [rows[0], rows[2], rows[3]]
            for label, model, h, m in rows:
                r = run_child(path, model, h, m, cache)
                results[(path, label.split(',')[0])] = r
                show(label if path == 'blocks' else label.replace(', cold cache', ''), r)
            if path == 'blocks':
                # the same warm cache, C compiled in the background by the first process
                for i, (label, model, h, m) in enumerate([rows[1], rows[1], rows[4], rows[4]]):
                    r = run_child(path, model, h, m, cache, compile_c=True)
                    results[('compiled', label.split(',')[0])] = r
                    show(label.replace('warm cache', 'C' if i % 2 else 'C starting'), r)
                    if i % 2 == 0:
                        wait_for_compiles(cache)
    if len(args.paths) == 2 and not args.skip_solves:
        print('\nsame local optimum (cost within 1e-4 relative) and verdict, before vs after:')
        for key in sorted({k[1] for k in results}):
            a, b = results.get(('casadi', key)), results.get(('blocks', key))
            c = results.get(('compiled', key))
            if c and b:
                print(f'  {key:<16} interpreted vs compiled C: cost {b["cost"]!r} vs '
                      f'{c["cost"]!r}, {b["iterations"]} vs {c["iterations"]} iterations')
            if a and b:
                rel = abs(a['cost'] - b['cost']) / abs(a['cost'])
                print(f'  {key:<16} cost {a["cost"]:.6f} vs {b["cost"]:.6f} '
                      f'(rel {rel:.1e}: {"same" if rel <= 1e-4 else "DIFFERENT"}), '
                      f'verified {a["verified"]} vs {b["verified"]}')
    if args.side_by_side:
        side_by_side(args.side_by_side)
    if args.spring_curve:
        for code in args.curve_code:
            for n in args.curve_workers:
                spring_curve_check(n, code)
    if args.subjects:
        subject_curve_check(args.subjects, args.subject_workers, args.subjects_before,
                            args.subjects_save, args.subject_starts)
    return 0


if __name__ == '__main__':
    sys.exit(main())
