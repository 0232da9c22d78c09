"""``model_study --per-subject``: every study subject at their own height, mass and measured
walking speed, one contact sequence, the recommendation against their preference."""
from __future__ import annotations

import time

from .solutions.solution_cache import write_json_atomic
from .tuning.model_study import CONDITIONS

# 0 and the locked toe verified for no body in the paper's sequence (README): not by default
PER_SUBJECT_CONDITIONS = ('0.56', '0.98', '1.4')


def per_subject(args, variants, study, options, machine: str) -> int:
    """``--per-subject``: run, print, write; 0 when it ran (``machine``: cores and CPU, for
    the file)."""
    from toe_study.model_comparison import preference_agreement
    from .tuning.subject_study import recommendation_spread, run_subjects, subjects_from_study
    conds = [c for c in CONDITIONS if c in args.conditions.split(',')]   # (main's choice)
    subjects = subjects_from_study(study, conds)
    if args.subjects:
        want = {int(x) for x in args.subjects.split(',') if x.strip()}
        subjects = [s for s in subjects if s.subject in want]
        if not subjects:
            raise ValueError(f'--subjects: none of {sorted(want)} in the study')
    doc = {'nodes_per_domain': args.nodes, 'machine': machine, 'conditions': conds,
           'sequence': args.sequence, 'mesh': args.mesh, 'per_subject': []}
    print(f'model study per subject: {len(subjects)} subject(s) x {len(conds)} condition(s), '
          f'{len(variants)} variant(s) ({doc["machine"]})', flush=True)
    t0 = time.perf_counter()
    for v in variants:
        print(f'variant {v.name}: {v.reason}', flush=True)
        doc['per_subject'].append({'name': v.name})

        def save(rows, entry=doc['per_subject'][-1]):
            rec = {r['subject']: r['recommended'] for r in rows if r['recommended'] is not None}
            entry.update(subjects=rows, spread=recommendation_spread(rows),
                         agreement=preference_agreement(rec, study.preference) if rec else None,
                         complete=len(rows) == len(subjects))
            if args.json:                       # after every subject: a long run keeps it
                write_json_atomic(args.json, doc)
        save(run_subjects(subjects, v, options, lambda s: print(s, flush=True), conds,
                          sequence=args.sequence, on_subject=save, mesh=args.mesh))
        entry = doc['per_subject'][-1]
        a = entry['agreement']
        print(f'{v.name}: recommendations {entry["spread"]["recommendations"]}; hit rate '
              + ('—' if a is None else f'{a["hits"]}/{a["n"]} = {a["hit_rate"]:.2f} (chance '
                 f'{a["chance_hit_rate"]:.2f})'), flush=True)
    doc['wall_time_s'] = time.perf_counter() - t0
    print(f'wall time {doc["wall_time_s"]:.0f} s ({doc["machine"]})')
    if args.json:
        write_json_atomic(args.json, doc)
        print(f'wrote {args.json}')
    return 0

