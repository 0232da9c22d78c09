#!/usr/bin/env python3
"""Is the speed-matched gait a property of the model or of its mesh? The study's optimum at
one condition solved again on finer meshes and with the mesh's acceleration bound loosened,
each solve warm from the last verified one.

Every counted model-study optimum sits on the transcription's acceleration bound (300 rad/s²
at joints, 30 m/s² at the hip point: a mesh device, not physics) and walks with about twice
the study's double support. If the double support, stance time and step length hold as the
mesh is refined and the bound is loosened, they are the formulation's answer; if they move
towards the study's, they were the mesh's. Each row is checked by the independent physics
check like every result and says which bounds are active.

    python scripts/mesh_refinement_gait.py --study ../shared/data/toe_experiment \\
        --condition 0.98 --sequence coincident --refine 2 --accels 300,1000 \\
        --json docs/benchmarks/mesh_refinement_gait.json

``--refine F``: each domain's Hermite-Simpson intervals times F (and the seed's mesh first);
``--accels``: joint acceleration bounds [rad/s²] (the hip point's scaled with them, 30 m/s²
at 300), each tried on every mesh: a bound's solves go from the seed's mesh to the finest,
each warm from the last verified one at that bound (a tighter bound is never started from a
looser one's solution: it would start hundreds of rad/s² outside its bound). The seed is
found as ``double_support_cost.py`` finds it.
Units: s, m, m/s, rad/s²; cost per metre / m g.
"""
from __future__ import annotations

import json
import sys
import time
from dataclasses import replace

from probe_args import finish, probe_document, probe_parser, probe_start
from toe_opt.errors import ToeOptError
from toe_opt.tuning.study_optimum import gait_row
from toe_opt.tuning.study_sequence import StudySequence

BASE_ACCEL = (300.0, 30.0)     # SolveOptions' joint [rad/s²] and hip point [m/s²] bounds


def refined(points, factor: int) -> list[int]:
    """Points per domain with each domain's intervals multiplied by ``factor``."""
    return [2 * ((int(n) - 1) // 2) * factor + 1 for n in points]


def main(argv=None) -> int:
    ap = probe_parser(__doc__.split('\n')[0])
    ap.add_argument('--refine', default='2', help='interval multipliers of the finer meshes')
    ap.add_argument('--accels', default='300,1000', help='joint acceleration bounds [rad/s^2]')
    ap.add_argument('--json', metavar='PATH')
    args = ap.parse_args(argv)
    try:
        factors = [int(x) for x in args.refine.split(',') if x.strip()]
        accels = [float(x) for x in args.accels.split(',') if x.strip()]
        if any(f < 1 for f in factors):
            raise ValueError('--refine: whole multipliers >= 1')
        if not accels or any(not a > 0 for a in accels):
            raise ValueError('--accels: positive rad/s^2')
        if args.max_iter < 1:
            raise ValueError('--max-iter: at least 1')
        log = lambda s: print(s, flush=True)   # noqa: E731
        t0 = time.perf_counter()
        params, options, cache, start = probe_start(args, log)
        seed = start.seed
        base_points = seed.options.get('domain_points') or ()
        if not base_points:
            raise ValueError('the seed has no per-domain points to refine')
        seed_accel = float(seed.options.get('max_joint_accel_rad_s2', BASE_ACCEL[0]))
        rows = [{'refine': 1, 'joint_accel_rad_s2': seed_accel, 'seed': True,
                 **gait_row(seed)}]
        log(f'seed: points {list(base_points)}, cost {rows[0]["cost"]:.4f}, double support '
            f'{rows[0]["double_support_s"]:.3f} s')
        for a in accels:
            start_from = seed            # each bound's mesh chain starts from the seed
            for f in [1] + [f for f in factors if f != 1]:
                if f == 1 and a == seed_accel:
                    continue                                    # the seed itself
                opts = replace(options, max_joint_accel_rad_s2=a,
                               max_base_accel_m_s2=BASE_ACCEL[1] * a / BASE_ACCEL[0])
                run = StudySequence(params, start.variant, args.sequence, opts, log,
                                    mesh='per-domain', cache=cache)
                pts = refined(base_points, f)
                run.use_mesh(False, pts)
                sol = run.solve(args.condition, start.speed_m_s, start_from, False)
                r = {'refine': f, 'joint_accel_rad_s2': a, 'seed': False, **gait_row(sol)}
                rows.append(r)
                log(f'refine x{f} {pts} at {a:.0f} rad/s^2: cost {r["cost"]:.4f}, double '
                    f'support {r["double_support_s"]:.3f} s, stance {r["stance_time_s"]:.3f} s, '
                    f'step {r["step_length_m"]:.3f} m, converged {r["converged"]}, verified '
                    f'{r["verified"]}; {", ".join(r["active_bounds"]) or "no active bound"}')
                if r['converged'] and r['verified']:
                    start_from = sol     # the next finer mesh at this bound starts here
    except (ValueError, OSError, ToeOptError) as exc:
        print(f'mesh_refinement_gait: error: {exc}', file=sys.stderr)
        return 2
    doc = probe_document(args, argv, 'mesh_refinement_gait.py', start.speed_m_s, t0, rows=rows)
    print(json.dumps({'speed_m_s': start.speed_m_s}))
    print(f'{"points":>16} {"accel":>6} {"DS s":>6} {"cost":>8} {"stance s":>8} {"step m":>7} '
          f'{"it":>5} counted  bounds')
    for r in rows:
        print(f'{str(r["domain_points"]):>16} {r["joint_accel_rad_s2"]:6.0f} '
              f'{r["double_support_s"]:6.3f} {r["cost"]:8.4f} {r["stance_time_s"]:8.3f} '
              f'{r["step_length_m"]:7.3f} {r["iterations"]:5d} '
              f'{"yes" if r["verified"] and r["converged"] else "no":>7}  '
              f'{", ".join(r["active_bounds"]) or "-"}')
    finish(doc, args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
