"""``spring_curve --subjects``: the spring curve of every study subject (height and mass from
the survey), the recommended tested spring per subject, and how often it is the subject's
highest-rated condition against the rate a random pick would reach. Stiffness in Nm/deg for
display; see :mod:`toe_opt.spring_curve_cli` for the command line."""
from __future__ import annotations

import sys

from .collocation.transcription import SolveOptions
from .model.anthropometry import Anthropometry
from .tuning.spring_curve import (MAX_ITER, TESTED_NM_PER_DEG, compute_curve, curve_json,
                                  nearest_tested)


def _recommend(doc: dict) -> dict[str, str]:
    """One subject's recommendations (condition labels): ``lowest_effort``, the tested
    condition of lowest J (the locked toe included); ``nearest_k_star``, the finite tested
    spring nearest to the verified free-k optimum ('' when there is none)."""
    from toe_study.model_comparison import condition_label
    o = doc['optimum']
    b = doc.get('best_tested_spring')
    return {'lowest_effort': condition_label(b['k_nm_per_deg']) if b else '',
            'nearest_k_star': condition_label(nearest_tested(o['k_nm_per_rad']))
            if o['verified'] and o['k_nm_per_rad'] is not None else ''}


def _subject_curve(task):
    """The curve document of one subject (runs in a pool process; its solve lines are
    printed as they come, prefixed with the subject)."""
    subj, height, mass, nodes, starts, grid = task
    params = Anthropometry.from_subject(height, mass, '9link')
    opts = SolveOptions(nodes_per_domain=nodes, toe='passive', max_iter=MAX_ITER)
    curve = compute_curve(params, grid, starts, opts,
                          log=lambda line: print(f'  S{subj}: {line.strip()}', flush=True))
    return curve_json(curve)


def _full_curves(who, nodes, starts, grid, workers, t0) -> dict[int, dict]:
    """Every subject's own multi-start curve, one subject per solver process."""
    import multiprocessing as mp
    import time
    from concurrent.futures import ProcessPoolExecutor, as_completed
    tasks = [(subj, h, m, nodes, starts, grid) for subj, h, m in who]
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context('spawn')) as pool:
        subject_of = {pool.submit(_subject_curve, t): t[0] for t in tasks}
        for n, fut in enumerate(as_completed(subject_of), 1):
            print(f'subject {subject_of[fut]} done ({n} of {len(tasks)}, '
                  f'{time.perf_counter() - t0:.0f} s)', flush=True)
        return {subj: f.result() for f, subj in subject_of.items()}


def subjects_main(args) -> int:
    from toe_study.model_comparison import preference_agreement
    from toe_study.study_data import load_preferences
    try:
        subjects, pref = load_preferences(args.subjects)
    except (ValueError, OSError) as exc:
        print(f'spring_curve: error: {exc}', file=sys.stderr)
        return 2
    import time
    rows, recommended, ok = [], {'lowest_effort': {}, 'nearest_k_star': {}}, True
    t0 = time.perf_counter()
    grid = sorted(set(args.stiffness or ()) | set(TESTED_NM_PER_DEG))
    starts = min(args.starts, 3)
    if args.starts > starts:
        print('spring_curve: --subjects uses at most 3 starts per point (the interpolation '
              'guess is too slow for 20 subjects)', flush=True)
    who = [(int(r['subject']), float(r['height_m']), float(r['mass_kg']))
           for _, r in subjects.iterrows()]
    if args.subject_ids:
        wanted = set(args.subject_ids)
        missing = sorted(wanted - {s for s, _, _ in who})
        if missing:
            print(f'spring_curve: error: no subject {", ".join(map(str, missing))} in '
                  f'{args.subjects} (it has {", ".join(str(s) for s, _, _ in who)})',
                  file=sys.stderr)
            return 2
        who = [w for w in who if w[0] in wanted]
    print(f'spring curves of {len(who)} subjects: {len(grid)} stiffnesses, '
          + (f'{starts} starts each' if args.subject_starts == 'full' else
             f'{starts} starts for the subject nearest the reference body, then each subject '
             'warm from the one before it') + f', {args.workers} solver processes', flush=True)
    if args.subject_starts == 'full':
        docs = _full_curves(who, args.nodes_per_domain, starts, grid, args.workers, t0)
    else:
        from .tuning.subject_chain import subject_curves
        opts = SolveOptions(nodes_per_domain=args.nodes_per_domain, toe='passive',
                            max_iter=MAX_ITER)
        docs = subject_curves(who, grid, starts, opts, max(1, args.workers),
                              log=lambda s: print(s, flush=True))
    for subj, *_ in who:
        doc = docs[subj]
        params = Anthropometry.from_subject(doc['height_m'], doc['mass_kg'], '9link')
        print(f'subject {subj}: {params.height_m:.2f} m / {params.mass_kg:.1f} kg', flush=True)
        rec = _recommend(doc)
        ok &= all(q['verified'] for q in doc['points']) and doc['optimum']['verified']
        for how, cond in rec.items():
            if cond:
                recommended[how][subj] = cond
        rows.append({'subject': subj, 'height_m': params.height_m, 'mass_kg': params.mass_kg,
                     'recommended': rec, 'optimum': doc['optimum'], 'points': doc['points'],
                     'wall_time_s': doc['wall_time_s']})
        print(f'  -> lowest-effort tested condition {rec["lowest_effort"] or "none"}, tested '
              f'spring nearest to k* {rec["nearest_k_star"] or "none"} (Nm/deg)', flush=True)
    agreement = {how: preference_agreement(r, pref) for how, r in recommended.items()}
    out = {'subjects': rows, 'agreement': agreement, 'subject_starts': args.subject_starts,
           'wall_time_s': time.perf_counter() - t0}
    for how, a in agreement.items():
        print(f'{how}: hit rate {a["hits"]}/{a["n"]} = {a["hit_rate"]:.2f} '
              f'(chance {a["chance_hit_rate"]:.2f})')
    print(f'wall time {out["wall_time_s"]:.0f} s')
    from .spring_curve_cli import write_outputs
    from .subject_plots import plot_subject_curves
    if not write_outputs(out, args.json, args.plot, plot_subject_curves):
        return 2
    return 0 if ok else 1
