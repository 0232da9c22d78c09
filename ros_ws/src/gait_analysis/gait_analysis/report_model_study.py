"""The HTML report's model-study section: per variant the points (winner sequence, cost, gait
figures, active bounds), the scoreboard against the study's Total means, the joint-curve fits,
the ranking beside the preference; per subject the recommendations and their hit rate. Reads
the JSON ``toe_opt model_study`` writes; links the curve figures written beside it."""
from __future__ import annotations

import html
import json
import os
import shutil

from .html_tables import fmt, img, table


def _points(v: dict) -> str:
    rows = [[p['condition'], 'yes' if p['verified'] else 'no', p.get('sequence') or '–',
             fmt(p.get('cost'), 4), fmt(p.get('stance_pct_gait_cycle'), 1),
             fmt(p.get('heel_off_pct_gait_cycle'), 1), fmt(p.get('stance_time_s')),
             fmt(p.get('step_length_m')), fmt(p.get('peak_toe_angle_deg'), 1),
             ', '.join(p.get('active_bounds') or []) or 'none']
            for p in v['points']]
    return table(rows, ['condition [Nm/deg]', 'verified', 'sequence', 'cost', 'stance %',
                        'heel-off %', 'stance [s]', 'step [m]', 'peak toe [deg]',
                        'active bounds'])


def _tried(v: dict) -> str:
    """Every sequence tried per condition, the losing ones too: cost and verdict."""
    seqs = v.get('sequences') or sorted({s for p in v['points']
                                         for s in p.get('sequences_tried') or {}})
    if not seqs:
        return ''

    def cell(p, s):
        x = (p.get('sequences_tried') or {}).get(s)
        if x is None:
            return '–'
        verdict = 'verified' if x.get('verified') else (
            'converged, not verified' if x.get('converged') else 'not converged')
        return f'{fmt(x.get("cost"), 4)} ({verdict})'
    rows = [[p['condition']] + [cell(p, s) for s in seqs] for p in v['points']]
    return (f'<p>contact sequences tried: {html.escape(", ".join(seqs))}</p>'
            + table(rows, ['condition [Nm/deg]'] + list(seqs)))


def _scoreboard(v: dict) -> str:
    rows = [[r['quantity'], ' '.join(fmt(x, 2) for x in r['model']),
             ' '.join(fmt(x, 2) for x in r['study']), ' '.join(fmt(x, 2) for x in r['error']),
             fmt(r['model_rho'], 2), fmt(r['study_rho'], 2), 'yes' if r['agree'] else 'no']
            for r in v.get('scoreboard', []) if r['group'] == 'Total']
    return table(rows, ['quantity', 'model (0 … inf)', 'study Total mean', 'error',
                        'model rho', 'study rho', 'trend agrees'])


def _curves(v: dict) -> str:
    rows = []
    for r in v.get('curve_scores', []):
        if r['group'] != 'Total':
            continue
        rms = 'rms_shape_deg' if r['scored'] == 'r2_shape' else 'rms_deg'
        rows.append([r['joint'], r['scored'],
                     ' '.join(f'{c}: {fmt(f[r["scored"]], 2)}'
                              for c, f in r['per_condition'].items()) or '–',
                     ' '.join(fmt(f[rms], 1) for f in r['per_condition'].values()) or '–',
                     fmt(r['mean_r2'], 2), 'yes' if r['meets_target'] else 'no'])
    return table(rows, ['joint', 'scored by', 'R² per condition', 'RMS [deg]', 'mean R²',
                        'R² ≥ 0.6'])


def _ranking(v: dict) -> str:
    rows = [[r['group'], ' < '.join(r['model_ranking']) or '–',
             ', '.join(r['preference_ranking']), fmt(r['rho'], 2)]
            for r in v.get('ranking', [])]
    return table(rows, ['group', 'by cost (lowest first)', 'by mean preference (best first)',
                        'rho'])


def _per_subject(doc: dict) -> str:
    out = []
    for e in doc.get('per_subject', []):
        rows = [[r['subject'], fmt(r['height_m'], 2), fmt(r['mass_kg'], 1),
                 ' '.join(f'{c}: {fmt(p["cost"], 3)}{"" if p["verified"] and p["converged"] else "✗"}'
                          for c, p in r['points'].items()),
                 r['recommended'] or '–', fmt(r.get('k_star_nm_per_deg'), 3)]
                for r in e['subjects']]
        a = e.get('agreement') or {}
        out.append(f'<h3>Per subject, variant {html.escape(e["name"])}</h3>'
                   + table(rows, ['subject', 'height [m]', 'mass [kg]',
                                  'cost per condition (✗: not verified)', 'recommended',
                                  'k* [Nm/deg]'])
                   + f'<p>hit rate against each subject\'s top-rated condition(s): '
                   f'{a.get("hits", "–")}/{a.get("n", "–")} = {fmt(a.get("hit_rate"), 2)} '
                   f'(chance {fmt(a.get("chance_hit_rate"), 2)})</p>')
    return ''.join(out)


def section_model_study(path: str, out: str) -> str:
    with open(path) as f:
        doc = json.load(f)
    stem = os.path.splitext(path)[0]
    parts = [f'<h2>The model against the study</h2><p>{html.escape(doc.get("machine", ""))}'
             f'; {doc.get("nodes_per_domain", "–")} points per domain</p>']
    for v in doc.get('variants', []):
        parts.append(f'<h3>Variant {html.escape(v["name"])}</h3>'
                     f'<p>{html.escape(v.get("reason", ""))}</p>'
                     + _points(v) + _tried(v) + _scoreboard(v) + _curves(v) + _ranking(v))
        fig = f'{stem}_curves_{v["name"]}.png'
        if os.path.isfile(fig):
            dst = os.path.join(out, os.path.basename(fig))
            if os.path.abspath(dst) != os.path.abspath(fig):
                shutil.copyfile(fig, dst)
            parts.append(img(dst, out))
    parts.append(_per_subject(doc))
    return ''.join(parts)
