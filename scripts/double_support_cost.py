#!/usr/bin/env python3
"""What the model's effort says about a human double support: the speed-matched optimum solved
again with its double support capped, each cap warm from the last.

The model's optima spend 0.26-0.28 s per step with both feet down where the study's subjects
spend about 0.10-0.16 s, and that is most of their stance-time error. A cap (SolveOptions.
max_double_support_s, a probe and not a model) asks how much more the model's walk costs
when it is held to shorter double supports at the same body, speed and spring: a few percent
says the landscape is flat there and the model barely prefers its own timing; tens of percent
say the effort itself rules the human timing out. Each capped optimum is checked by the
independent physics check like every result, and its row says whether it sits on the cap.

    python scripts/double_support_cost.py --study ../shared/data/toe_experiment \\
        --condition 0.98 --sequence coincident --caps 0.24,0.20,0.16,0.12 \\
        --json docs/benchmarks/double_support_cost.json --figure docs/figures/double_support_cost.png

``--start reference`` solves every cap from the shipped passive reference instead of from
the last capped solve (a start outside the uncapped optimum's basin: from there IPOPT crept
for 3000 iterations at every cap). Without ``--seed`` the uncapped optimum is solved first as ``model_study --sequences SEQUENCE
--max-iter 3000`` solves it, all five conditions (its solves cache makes that instant after
such a run); ``--seed FILE`` starts from a solution file (e.g. an entry of the study cache). Units: s, m, m/s; cost per metre / m g.
"""
from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import replace

from probe_args import finish, probe_document, probe_parser, probe_start
from toe_opt.errors import ToeOptError
from toe_opt.solutions.reference import load_reference
from toe_opt.solutions.solution import StepSolution
from toe_opt.tuning.model_study import CONDITIONS
from toe_opt.tuning.study_optimum import gait_row
from toe_opt.tuning.study_sequence import StudySequence


def study_double_support_s(stance_time_s: float, stance_pct: float) -> float:
    """Double support per step [s] of a symmetric gait from its stance time and stance
    fraction of the cycle: stance minus half the cycle."""
    return stance_time_s * (1.0 - 50.0 / stance_pct)


def row(cap: float | None, sol: StepSolution, base_cost: float | None) -> dict:
    r = gait_row(sol)
    return {'cap_s': cap, **r, 'cost_rise_pct': None if base_cost is None
            else 100.0 * (r['cost'] / base_cost - 1)}


def main(argv=None) -> int:
    ap = probe_parser(__doc__.split('\n')[0])
    ap.add_argument('--caps', default='0.24,0.20,0.16,0.12', help='double support caps [s]')
    ap.add_argument('--start', choices=('optimum', 'reference'), default='optimum',
                    help='each cap from the last verified capped solve (first: the uncapped '
                    "optimum), or from the shipped passive reference (another basin's start)")
    ap.add_argument('--json', metavar='PATH')
    ap.add_argument('--figure', metavar='PNG')
    args = ap.parse_args(argv)
    try:
        caps = [float(x) for x in args.caps.split(',') if x.strip()]
        if not caps or any(not 0 < c < 1 for c in caps):
            raise ValueError('--caps: seconds in (0, 1)')
        i = CONDITIONS.index(args.condition)
        log = lambda s: print(s, flush=True)   # noqa: E731
        t0 = time.perf_counter()
        params, options, cache, start = probe_start(args, log)
        v, speed, seed, means = start.variant, start.speed_m_s, start.seed, start.means
        study_ds = study_double_support_s(means['stance_time_s'][i],
                                          means['stance_pct_gait_cycle'][i])
        rows = [row(None, seed, None)]
        base = rows[0]['cost']
        log(f'uncapped: double support {rows[0]["double_support_s"]:.3f} s, cost {base:.4f}; '
            f'the study (Total, {args.condition} Nm/deg): {study_ds:.3f} s')
        ref = load_reference('9link', 'passive') if args.start == 'reference' else None
        for cap in caps:
            run = StudySequence(params, v, args.sequence,
                                replace(options, max_double_support_s=cap), log, cache=cache)
            # on the seed's own mesh (then re-meshed as model_study does): the costs compare
            # at one mesh; from the reference, on the uncapped optimum's
            run.use_mesh(False, (seed if ref is None else start.seed).options.get(
                'domain_points') or ())
            sol = run.solve(args.condition, speed, seed if ref is None else ref, False)
            rows.append(row(cap, sol, base))
            r = rows[-1]
            log(f'cap {cap:.3f} s: double support {r["double_support_s"]:.3f} s, cost '
                f'{r["cost"]:.4f} ({r["cost_rise_pct"]:+.1f} %), stance {r["stance_time_s"]:.3f} s, '
                f'step {r["step_length_m"]:.3f} m, converged {r["converged"]}, verified '
                f'{r["verified"]}')
            if r['converged'] and r['verified']:
                seed = sol
    except (ValueError, OSError, ToeOptError) as exc:
        print(f'double_support_cost: error: {exc}', file=sys.stderr)
        return 2
    doc = probe_document(args, argv, 'double_support_cost.py', speed, t0, start=args.start,
                         study_double_support_s=study_ds, rows=rows)
    print(json.dumps({k: doc[k] for k in ('speed_m_s', 'study_double_support_s')}))
    print(f'{"cap s":>6} {"DS s":>6} {"cost":>8} {"rise":>7} {"stance s":>8} {"step m":>7} '
          f'verified  bounds')
    for r in rows:
        cap = '-' if r['cap_s'] is None else f'{r["cap_s"]:.3f}'
        rise = '' if r['cost_rise_pct'] is None else f'{r["cost_rise_pct"]:+.1f}%'
        print(f'{cap:>6} {r["double_support_s"]:6.3f} {r["cost"]:8.4f} {rise:>7} '
              f'{r["stance_time_s"]:8.3f} {r["step_length_m"]:7.3f} '
              f'{"yes" if r["verified"] and r["converged"] else "no":>8}  '
              f'{", ".join(r["active_bounds"]) or "-"}')
    finish(doc, args.json)
    if args.figure:
        _figure(doc, args.figure)
        print(f'wrote {args.figure}')
    return 0


def _figure(doc: dict, path: str) -> None:
    import textwrap
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    kinds = (('o', 'tab:blue', 'verified optimum', lambda r: r['converged'] and r['verified']),
             ('v', 'tab:orange', 'verified, not converged: an upper bound',
              lambda r: r['verified'] and not r['converged']),
             ('x', 'tab:red', 'not verified', lambda r: not r['verified']))
    for marker, colour, label, pick in kinds:
        rows = [r for r in doc['rows'] if pick(r)]
        if rows:
            ax.plot([r['double_support_s'] for r in rows], [r['cost'] for r in rows], marker,
                    color=colour, ls='none', label=label)
    ax.axvline(doc['study_double_support_s'], ls='--', color='k',
               label=f'study (Total mean, {doc["condition"]} Nm/deg)')
    ax.set_xlabel('double support per step [s]')
    ax.set_ylabel('effort per metre [/ m g]')
    cmd = '\n'.join(textwrap.wrap(doc.get('command', ''), 95))
    ax.set_title(f'{doc["variant"]}, {doc["sequence"]}, {doc["condition"]} Nm/deg, caps from '
                 f'the {"shipped reference" if doc.get("start") == "reference" else "optimum"},\n'
                 f'{doc["speed_m_s"]:.3f} m/s, {doc["height_m"]:.2f} m / {doc["mass_kg"]:.0f} kg, '
                 f'{doc["machine"]}\n{cmd}', fontsize=7)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == '__main__':
    sys.exit(main())
