"""``ros2 run toe_opt model_study``: every formulation variant against the study, scored.

For one body (``--height``, ``--mass``) each variant of :mod:`toe_opt.tuning.model_study` is
solved at the five tested conditions, in every admissible contact sequence (the cheapest
verified one wins), at the study's measured walking speed (its Total mean per condition;
``--speed`` for one speed). The scoreboard puts each model value beside the study's mean per
group (Total, Group 1 tall, Group 2 short), with the error and the trend agreement, and ranks
the conditions by cost beside the mean preference ranking. Every variant is reported, the
losing ones too. Nothing in the model is fitted to the study's outcomes.

Exit status: 0 when it ran (whatever the scores); 2 on bad arguments or unreadable data.
"""
from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
import time

from .collocation.swing_clearance import RULES as CLEARANCE_RULES
from .collocation.transcription import SolveOptions
from .errors import ToeOptError
from .model.anthropometry import Anthropometry
from .model.gait_domains import sequences_for
from .solutions.solution_cache import write_json_atomic
from .machine import cpu_name
from .model_study_per_subject import PER_SUBJECT_CONDITIONS, per_subject
from .model_study_text import summary_lines
from .tuning.model_study import CONDITIONS, run_variant
from .tuning.study_cache import StudyCache, cache_dir as study_cache_dir
from .tuning.study_sequence import MESHES
from .tuning.variants import VARIANTS, variant_named


def _cpu() -> str:
    return f'{os.cpu_count()} x {cpu_name()}'


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog='model_study', description=__doc__.split('\n')[0])
    ap.add_argument('--height', type=float, default=1.83, help='body height [m]')
    ap.add_argument('--mass', type=float, default=80.0, help='body mass [kg]')
    ap.add_argument('--study', metavar='DIR', help="the study's published data "
                    '(speeds and the scoreboard); without it --speed is needed')
    ap.add_argument('--speed', type=float, help='one walking speed [m/s] for every condition')
    ap.add_argument('--variants', default=','.join(v.name for v in VARIANTS),
                    help='comma-separated variant names (default: all)')
    ap.add_argument('--conditions', default=None,
                    help='comma-separated subset of 0,0.56,0.98,1.4,inf (default: all five; '
                    'with --per-subject 0.56,0.98,1.4)')
    ap.add_argument('--nodes', type=int, default=11,
                    help="collocation points per domain of the paper's sequence (a sequence "
                    'with fewer domains gets as many points per step)')
    ap.add_argument('--mesh', choices=MESHES, default='equal-step',
                    help="equal-step: the step's intervals shared by domain duration (one time "
                    'step); per-domain: the same points in every domain')
    ap.add_argument('--max-iter', type=int, default=500, help='IPOPT iterations per solve')
    ap.add_argument('--clearance', choices=CLEARANCE_RULES, default='points',
                    help="the swinging foot's 1 cm clearance: at the first domain's points from "
                    "the third on (points: the mesh sets its times) or on a parabola over the "
                    "swing's time (envelope)")
    ap.add_argument('--toe-damping', type=float, default=0.0, metavar='B',
                    help='a damper beside the spring toe [N m s/rad] (default 0: none)')
    ap.add_argument('--max-wall-time', type=float, default=0.0,
                    help='seconds per solve (default 0: none, so that --max-iter alone ends a '
                    "solve and a result does not depend on the machine's speed)")
    ap.add_argument('--cache', metavar='DIR', default=study_cache_dir(),
                    help='converged solves are kept here and a rerun takes them instead of '
                    'solving again (default $TOETUNE_STUDY_CACHE or ~/.cache/toetune/study)')
    ap.add_argument('--no-cache', action='store_true', help='solve everything again')
    ap.add_argument('--per-subject', action='store_true',
                    help="instead: every study subject at their own height, mass and measured "
                    "speed (needs --study; one contact sequence, --sequence; conditions "
                    'default 0.56,0.98,1.4), the recommendation against their preference')
    ap.add_argument('--subjects', help='with --per-subject: comma-separated subject numbers')
    ap.add_argument('--sequence', default='paper',
                    help='with --per-subject: the 9-link contact sequence (default paper)')
    ap.add_argument('--sequences', help='comma-separated contact sequences each variant tries '
                    '(default: its own; a subset makes a partial study, and the file says so)')
    ap.add_argument('--json', metavar='PATH', help='write the results here')
    return ap


def _only_sequences(variants, text: str):
    """``variants`` restricted to the sequences named in ``text``; ValueError for an unknown
    sequence or a variant left with none."""
    from dataclasses import replace
    want = [x.strip() for x in text.split(',') if x.strip()]
    known = sequences_for('9link')
    if not want or set(want) - set(known):
        raise ValueError(f'--sequences: unknown {sorted(set(want) - set(known))}; use '
                         f'{", ".join(known)}')
    out = []
    for v in variants:
        seqs = tuple(s for s in (v.sequences or known) if s in want)
        if not seqs:
            raise ValueError(f'--sequences: variant {v.name} tries none of {", ".join(want)}')
        out.append(replace(v, sequences=seqs))
    return out


def _study(args):
    if not args.study:
        return None
    from toe_study.study_data import load_study
    return load_study(args.study)


def _curve_scores(points, study, curves):
    from toe_study.joint_curves import curve_scores
    from toe_study.model_comparison import GROUPS
    return curve_scores(points, study, curves, GROUPS)


def _figures(doc: dict, study, curves: dict, json_path: str) -> list[str]:
    """One stance-curve PNG per variant beside the JSON file (Total group)."""
    from toe_study.joint_curves import study_curve_table
    from .model_study_plots import plot_stance_curves
    table = study_curve_table(study, curves)
    stem = os.path.splitext(json_path)[0]
    caption = (f'{doc.get("command", "model_study")}\n{doc["height_m"]:.2f} m / '
               f'{doc["mass_kg"]:.0f} kg, {doc["mesh"]} mesh, {doc["machine"]}')
    return [plot_stance_curves(v, table, f'{stem}_curves_{v["name"]}.png', caption=caption)
            for v in doc['variants']]


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    command = shlex.join(['model_study'] + list(sys.argv[1:] if argv is None else argv))
    try:
        variants = [variant_named(v.strip()) for v in args.variants.split(',') if v.strip()]
        if args.sequences:
            variants = _only_sequences(variants, args.sequences)
        given = {x.strip() for x in (args.conditions or ','.join(
            PER_SUBJECT_CONDITIONS if args.per_subject else CONDITIONS)).split(',')}
        conds = tuple(c for c in CONDITIONS if c in given)
        unknown = given - set(CONDITIONS)
        args.conditions = ','.join(conds)
        if unknown or not conds:
            raise ValueError(f'--conditions: unknown {sorted(unknown)}; use {",".join(CONDITIONS)}')
        if not (1.2 <= args.height <= 2.2 and 30 <= args.mass <= 150):
            raise ValueError('--height 1.2..2.2 m and --mass 30..150 kg')
        if not (math.isfinite(args.max_wall_time) and args.max_wall_time >= 0):
            raise ValueError('--max-wall-time: seconds >= 0 (0: none)')
        if not (math.isfinite(args.toe_damping) and 0 <= args.toe_damping <= 5):
            raise ValueError('--toe-damping: 0 to 5 N m s/rad')
        if args.max_iter < 1:
            raise ValueError('--max-iter: at least 1')
        study = _study(args)
        if args.speed is not None:
            if not (math.isfinite(args.speed) and 0.1 <= args.speed <= 3.0):
                raise ValueError('--speed: 0.1 to 3.0 m/s')
            speeds = {c: args.speed for c in conds}
        elif study is not None:
            from toe_study.model_comparison import study_speeds
            speeds = study_speeds(study)
        elif any(v.speed_matched for v in variants):
            raise ValueError('a speed-matched variant needs --study DIR or --speed')
        else:
            speeds = {}
        params = Anthropometry.from_subject(args.height, args.mass, '9link')
        if args.per_subject and study is None:
            raise ValueError('--per-subject needs --study DIR')
        if args.sequence not in sequences_for('9link'):
            raise ValueError(f'--sequence: unknown {args.sequence!r}; use '
                             f'{", ".join(sequences_for("9link"))}')
        options = SolveOptions(nodes_per_domain=args.nodes, max_iter=args.max_iter,
                               max_wall_time_s=args.max_wall_time,
                               swing_clearance_rule=args.clearance,
                               toe_damping_nm_s_per_rad=args.toe_damping)
        if args.per_subject:
            return per_subject(args, variants, study, options, _cpu())
        cache = None if args.no_cache or not args.cache else StudyCache(args.cache)
        doc = {'height_m': args.height, 'mass_kg': args.mass, 'nodes_per_domain': args.nodes,
               'swing_clearance_rule': args.clearance, 'toe_damping_nm_s_per_rad': args.toe_damping,
               'mesh': args.mesh, 'speeds_m_s': {c: speeds.get(c) for c in conds}, 'machine': _cpu(),
               'sequences': args.sequences or 'every variant\'s own', 'command': command,
               'solves_cache': None if cache is None else cache.directory,
               'variants': []}
        print(f'model study {args.height:.2f} m / {args.mass:.1f} kg, {len(variants)} '
              f'variant(s) x {len(conds)} condition(s), {args.nodes} points per domain '
              f'of the paper sequence, {args.mesh} mesh ({doc["machine"]})', flush=True)
        if cache is not None:
            print(f'solves cache: {cache.directory} (--no-cache to solve everything again)',
                  flush=True)
        t0 = time.perf_counter()
        curves = None               # the study's joint-angle curves, read once
        if study is not None:
            from toe_study.joint_curves import load_angle_curves
            curves = load_angle_curves(args.study)
        seeds = None                # a speed-matched variant's solutions seed the next one
        for v in variants:
            print(f'variant {v.name}: {v.reason}', flush=True)
            solved: dict = {}
            points = run_variant(params, v, speeds, options, lambda s: print(s, flush=True),
                                 conds, seeds=seeds if v.speed_matched else None,
                                 solved=solved, mesh=args.mesh, cache=cache)
            if v.speed_matched:
                seeds = solved
            entry = {'name': v.name, 'reason': v.reason, 'objective': v.objective,
                     'speed_matched': v.speed_matched,
                     'sequences': list(v.sequences or sequences_for('9link')), 'points': points}
            if study is not None:
                from toe_study.model_comparison import preference_ranking, scoreboard
                entry['scoreboard'] = scoreboard(points, study, args.study)
                entry['ranking'] = preference_ranking(points, study)
                entry['curve_scores'] = _curve_scores(points, study, curves)
            doc['variants'].append(entry)
            if args.json:                       # after every variant: a long run keeps it
                write_json_atomic(args.json, doc)
        doc['wall_time_s'] = time.perf_counter() - t0
    except (ValueError, OSError, ToeOptError) as exc:
        print(f'model_study: error: {exc}', file=sys.stderr)
        return 2
    for line in summary_lines(doc):
        print(line)
    if args.json:
        try:
            write_json_atomic(args.json, doc)
            print(f'wrote {args.json}')
            if study is not None:
                for path in _figures(doc, study, curves, args.json):
                    print(f'wrote {path}')
        except OSError as exc:
            print(f'model_study: error: {exc}', file=sys.stderr)
            return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
