"""The arguments the model-study probes share (double_support_cost, mesh_refinement_gait):
the body [m, kg], the study's data folder, the condition [Nm/deg], the contact sequence and
the speed-matched variant of the optimum they start from, a seed file and the iteration cap;
and the head and end of the JSON document each writes."""
from __future__ import annotations

import argparse
import os
import sys
import time

from toe_opt.collocation.options import SolveOptions
from toe_opt.collocation.swing_clearance import RULES as CLEARANCE_RULES
from toe_opt.machine import cpu_name
from toe_opt.model.anthropometry import Anthropometry
from toe_opt.solutions.solution_cache import write_json_atomic
from toe_opt.tuning.model_study import CONDITIONS
from toe_opt.tuning.study_cache import StudyCache, cache_dir
from toe_opt.tuning.study_optimum import study_optimum


def probe_parser(description: str) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument('--height', type=float, default=1.83)
    ap.add_argument('--mass', type=float, default=80.0)
    ap.add_argument('--study', required=True, metavar='DIR')
    ap.add_argument('--condition', default='0.98', choices=[c for c in CONDITIONS if c != 'inf'])
    ap.add_argument('--sequence', default='coincident')
    ap.add_argument('--variant', default='speed-effort')
    ap.add_argument('--seed', metavar='FILE', help='the optimum to start from (a solution file)')
    ap.add_argument('--max-iter', type=int, default=3000)
    ap.add_argument('--clearance', choices=CLEARANCE_RULES, default='points',
                    help="the swinging foot's clearance rule (SolveOptions.swing_clearance_rule)")
    ap.add_argument('--toe-damping', type=float, default=0.0, metavar='B',
                    help='a damper beside the spring toe [N m s/rad]')
    return ap


def probe_start(args, log):
    """(body, solve options, study cache or None, the StudyOptimum to start from) of parsed
    probe arguments; ValueError / OSError / ToeOptError as study_optimum raises them."""
    params = Anthropometry.from_subject(args.height, args.mass, '9link')
    options = SolveOptions(max_iter=args.max_iter, swing_clearance_rule=args.clearance,
                           toe_damping_nm_s_per_rad=args.toe_damping)
    folder = cache_dir()
    cache = StudyCache(folder) if folder else None
    start = study_optimum(args.study, params, args.variant, args.sequence, args.condition,
                          options, log, cache, args.seed)
    return params, options, cache, start


def probe_document(args, argv, script: str, speed_m_s: float, t0: float, **fields) -> dict:
    """The probe's JSON document: the body, condition, sequence, variant and speed [m/s],
    ``fields``, the machine, the command that made it (``argv``, default the process's) and
    its wall time [s] since ``t0``."""
    return {'height_m': args.height, 'mass_kg': args.mass, 'condition': args.condition,
            'sequence': args.sequence, 'variant': args.variant, 'speed_m_s': speed_m_s,
            **fields, 'machine': f'{os.cpu_count()} x {cpu_name()}',
            'command': f'python scripts/{script} ' + ' '.join(argv or sys.argv[1:]),
            'wall_time_s': time.perf_counter() - t0}


def finish(doc: dict, json_path: str | None) -> None:
    """Print the wall time and machine; write ``doc`` to ``json_path`` (atomically) if given."""
    print(f'wall time {doc["wall_time_s"]:.0f} s ({doc["machine"]})')
    if json_path:
        write_json_atomic(json_path, doc)
        print(f'wrote {json_path}')
