"""``ros2 run gait_analysis report --out DIR [--solution J] [--spring-curve J] [--sweep J]
[--experiment DIR] [--bag BAG] [--model-study J]``: one static HTML page (index.html + PNG figures) gathering a
solve, the spring curve (which spring, and the five-spring predictions against the
experiment), a sweep, the study's statistics, a bag's gait events and the model study, to look at rather than
read JSON."""
from __future__ import annotations

import argparse
import html
import json
import os
import sys
import time

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .html_tables import fmt as _fmt, img as _img, table as _table  # noqa: E402
from .json_safe import write_text  # noqa: E402
from .report_model_study import section_model_study  # noqa: E402


def section_solution(path: str, out: str) -> str:
    from toe_opt.plots import plot_solution
    from toe_opt.solutions.solution import StepSolution
    from toe_opt.model.walker import Walker
    sol = StepSolution.load(path)
    w = Walker(sol.params)
    s = sol.summary(w)
    figs = plot_solution(sol, w, out)
    rows = [[d['name'], _fmt(d['t_start_s']), _fmt(d['t_end_s']), _fmt(d['stiffness_nm_per_deg'])]
            for d in s['domains']]
    return (f'<h2>Step optimisation: {s["model"]}, {s["height_m"]:.2f} m / {s["mass_kg"]:.0f} kg'
            '</h2>' + _table([[s['ipopt_status'], s['iterations'], _fmt(s['cost'], 4),
                              s['sequence'], _fmt(s['step_length_m']), _fmt(s['speed_m_s']),
                              _fmt(s['step_time_s']),
                              _fmt(s['push_off_stiffness_nm_per_deg']),
                              ', '.join(s['active_bounds']) or 'none']],
                             ['IPOPT status', 'iterations', 'cost', 'contact sequence',
                              'step length [m]', 'speed [m/s]', 'step time [s]',
                              'push-off k [Nm/deg]', 'active bounds'])
            + _table(rows, ['domain', 'start [s]', 'end [s]', 'toe stiffness [Nm/deg]'])
            + ''.join(_img(f, out) for f in figs))


def section_sweep(path: str, out: str) -> str:
    from toe_opt.plots import plot_sweep
    doc = json.load(open(path))
    figs = plot_sweep(doc, out)
    rows = [[p['role'], _fmt(p['height_m'], 2), _fmt(p['mass_kg'], 1), p['status'],
             p['iterations'], _fmt(p['cost'], 4), _fmt(p['speed_m_s']),
             _fmt(p['push_off_nm_per_deg'])] for p in doc['points']]
    sens = [[axis] + [_fmt(doc['sensitivity'][axis].get(k)) for k in
                      ('cost', 'step_length_m', 'speed_m_s', 'push_off_nm_per_deg')]
            for axis in ('height', 'mass')]
    paper = doc.get('paper_sensitivity_height', {})
    sens.append(['height (paper)', paper.get('cost', '–'), paper.get('step_length_m', '–'),
                 paper.get('speed_m_s', '–'), '–'])
    return (f'<h2>Sweep: {doc["n_converged"]}/{doc["n_points"]} converged, '
            f'{doc["workers"]} workers, {doc["wall_time_s"]:.0f} s</h2>'
            + _table(sens, ['S = (dy/y0)/(dx/x0)', 'cost', 'step length', 'speed',
                            'push-off k'])
            + ''.join(_img(f, out) for f in figs)
            + '<details><summary>all points</summary>'
            + _table(rows, ['role', 'height', 'mass', 'status', 'it', 'cost', 'speed',
                            'k push-off']) + '</details>')


def _rho(v):
    return '–' if v is None else f'{v:+.2f}'


def section_spring_curve(path: str, out: str) -> str:
    """J(k), k*, the recommended spring and the predictions for the tested springs."""
    from toe_opt.plots import plot_spring_curve
    from toe_opt.tuning.curve_result import predictions
    doc = json.load(open(path))
    fig = plot_spring_curve(doc, out)
    o = doc['optimum']
    head = (f'<h2>Which toe spring: {html.escape(doc["model"])}, {doc["height_m"]:.2f} m / '
            f'{doc["mass_kg"]:.0f} kg (passive spring, J(k))</h2>'
            f'<p>Free-k optimum k* = <b>{_fmt(o["k_nm_per_deg"])} Nm/deg</b> '
            f'({_fmt(o["k_nm_per_rad"], 1)} N&middot;m/rad), cost {_fmt(o["cost"], 4)}, '
            f'{"verified" if o["verified"] else "NOT verified"}; {html.escape(o["note"])}. '
            f'Tested spring nearest to k*: '
            f'<b>{html.escape(str(doc.get("nearest_tested_spring_nm_per_deg")))} Nm/deg</b>; '
            f'tested condition of lowest effort: '
            f'<b>{html.escape(str((doc.get("best_tested_spring") or {}).get("k_nm_per_deg")))}'
            f' Nm/deg</b>. {html.escape(doc.get("locked_vs_spring") or "")} '
            f'Points not verified: '
            f'{", ".join(str(q["k_nm_per_deg"]) for q in doc["points"] if not q["verified"]) or "none"}.'
            f' Wall time {doc.get("wall_time_s", 0):.0f} s.</p>')
    cols = ['k_nm_per_deg', 'cost', 'heel_off_pct_gait_cycle', 'stance_pct_gait_cycle',
            'stance_time_s', 'step_length_m', 'speed_m_s', 'peak_toe_angle_deg',
            'peak_toe_torque_nm', 'toe_work_j']
    names = ['k [Nm/deg]', 'J', 'heel-off [% GC]', 'stance [% GC]', 'stance [s]',
             'step [m]', 'speed [m/s]', 'toe peak [deg]', 'toe torque peak [N m]',
             'toe work [J/cycle]']
    row = lambda q: [q['k_nm_per_deg']] + [_fmt(q[c], 3) for c in cols[1:]]  # noqa: E731
    pred = _table([row(q) for q in predictions(doc)], names)
    allp = _table([row(q) + [f'{q["agreeing_starts"]}/{q["starts"]}',
                             'verified' if q['verified'] else 'NOT verified']
                   for q in doc['points']], names + ['starts at best', 'check'])
    parts = [head, _img(fig, out), '<h3>Predictions for the five tested springs</h3>', pred]
    comp = doc.get('experiment_comparison') or []
    if comp:
        parts += ['<h3>Model trends against the experiment (Spearman rho across the '
                  'conditions 0 &lt; 0.56 &lt; 0.98 &lt; 1.4 &lt; &infin;)</h3>',
                  _table([[r['quantity'], r['group'], _rho(r['model_rho']),
                           _rho(r['experiment_rho']), 'yes' if r['agree'] else 'no', r['note']]
                          for r in comp],
                         ['quantity', 'group', 'model rho', 'experiment rho', 'agree', 'note']),
                  _img(plot_comparison(comp, out), out)]
    parts += ['<details><summary>every grid point</summary>', allp, '</details>']
    return ''.join(parts)


def plot_comparison(rows: list[dict], out: str) -> str:
    """Model and experiment (Total) per quantity across the conditions, each scaled to its
    own range, so that trends can be compared by eye."""
    total = [r for r in rows if r['group'] == 'Total' and r['experiment'] is not None]
    fig, axes = plt.subplots(1, len(total), figsize=(3.0 * len(total), 3.0), squeeze=False)
    for ax, r in zip(axes[0], total):
        x = np.arange(len(r['conditions']))
        for key, style, label in (('model', 'ko-', 'model'), ('experiment', 'bs--',
                                                               'experiment (mean)')):
            y = np.array([np.nan if v is None else v for v in r[key]], float)
            if np.isfinite(y).sum() >= 2 and np.nanmax(y) > np.nanmin(y):
                y = (y - np.nanmin(y)) / (np.nanmax(y) - np.nanmin(y))
            else:
                y = np.full_like(y, 0.5)
            ax.plot(x, y, style, ms=4, label=label)
        ax.set_xticks(x, r['conditions'], fontsize=7)
        ax.set_title(f'{r["quantity"]}\nrho model {_rho(r["model_rho"])}, exp '
                     f'{_rho(r["experiment_rho"])}', fontsize=8)
        ax.set_yticks([])
    axes[0][0].legend(fontsize=7)
    axes[0][0].set_ylabel('scaled to own range')
    fig.tight_layout()
    path = os.path.join(out, 'model_vs_experiment.png')
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def section_experiment(data_dir: str, out: str) -> str:
    from .experiment_report import GROUP_TITLES, GROUPS, PARAMETERS, analyse, plot
    from .study import statistics as st
    from toe_study.conditions import CONDITIONS
    from toe_study.study_data import load_study
    study = load_study(data_dir)
    result = analyse(study, lambda col: print(f'report:   statistics: {col} ...', flush=True))
    print('report:   figures ...', flush=True)
    figs = plot(study, result, os.path.join(out, 'experiment'))
    parts = ['<h2>Human experiment (published per-subject data)</h2>']
    rows = []
    for col, (title, unit, scale) in PARAMETERS.items():
        for g in GROUPS:
            r = result['spatiotemporal'][col][g]
            d = r['describe']
            rows.append([f'{title} [{unit}]', GROUP_TITLES[g]]
                        + [f'{d[c]["mean"] * scale:.3f} ± {d[c]["sd"] * scale:.3f}'
                           for c in CONDITIONS]
                        + [f'{r[st.PAPER_BETWEEN]["p_value"]:.4f}',
                           f'{r[st.WITHIN_RM]["p_value"]:.4f}'])
    parts += ['<h3>Spatiotemporal parameters, mean ± SD per condition [Nm/deg]</h3>',
              _table(rows, ['parameter', 'group', *CONDITIONS, 'ANOVA p (paper)',
                            'RM-ANOVA p'])]
    pairs = []
    for col, (title, _, _) in PARAMETERS.items():
        for g in GROUPS:
            for p in result['spatiotemporal'][col][g][st.PAPER_BETWEEN]['pairwise']:
                if p['p_value'] < 0.05:
                    pairs.append([title, GROUP_TITLES[g], f'{p["a"]} vs {p["b"]}',
                                  f'{p["p_value"]:.4f}'])
    parts += ['<h3>Significant pairs, Tukey HSD (paper method, p &lt; 0.05)</h3>',
              _table(pairs, ['parameter', 'group', 'pair', 'p'])]
    prows = []
    for g in GROUPS:
        d = result['preference'][g]
        sig = [f'{p["a"]} vs {p["b"]} (p = {p["p_value"]:.4f})'
               for p in d[st.PAPER_NONPARAMETRIC]['pairwise'] if p['p_value'] < 0.05]
        prows.append([GROUP_TITLES[g]] + [f'{d["describe"][c]["mean"]:.2f} ± '
                                          f'{d["describe"][c]["sd"]:.2f}' for c in CONDITIONS]
                     + [f'{d[st.PAPER_NONPARAMETRIC]["p_value"]:.4f}', '; '.join(sig) or '–'])
    parts += ['<h3>Preference (1–5), mean ± SD; Friedman + Wilcoxon/Bonferroni</h3>',
              _table(prows, ['group', *CONDITIONS, 'Friedman p', 'significant pairs'])]
    return ''.join(parts) + ''.join(_img(f, out) for f in figs)


def section_bag(bag: str, out: str) -> str:
    from .io.bag_read import read_lab_bag
    from .events.offline import detect_events
    lab = read_lab_bag(bag)
    events, warnings = detect_events(lab.markers, lab.plates)
    fig, ax = plt.subplots(figsize=(9, 3.2))
    for p in lab.plates:
        ax.plot(p.t, p.force[:, 2], lw=0.8, label=p.name)
    colors = {'heel_strike': 'g', 'toe_off': 'r', 'heel_off': 'b'}
    for e in events:
        ax.axvline(e.time_s, color=colors.get(e.type, 'k'), lw=0.8,
                   ls='-' if e.source == 'force_plate' else ':')
    ax.set_xlabel('time [s]')
    ax.set_ylabel('vertical force [N]')
    ax.set_title('plates with events (green strike, red toe-off, blue heel-off; '
                 'solid: plate, dotted: markers)', fontsize=8)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = os.path.join(out, 'bag_events.png')
    fig.savefig(path, dpi=110)
    plt.close(fig)
    counts = {}
    for e in events:
        counts[(e.source, e.side, e.type)] = counts.get((e.source, e.side, e.type), 0) + 1
    return (f'<h2>Gait events: {html.escape(bag)}</h2>'
            + _table([[*k, n] for k, n in sorted(counts.items())],
                     ['source', 'side', 'type', 'count'])
            + ('<p>warnings: ' + html.escape('; '.join(lab.warnings + warnings)) + '</p>'
               if lab.warnings or warnings else '') + _img(path, out))


CSS = ('body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:'
       'collapse;margin:8px 0}td,th{border:1px solid #ccc;padding:2px 6px;font-size:13px}'
       'img{max-width:100%;display:block;margin:6px 0}')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='report', description=__doc__.splitlines()[0])
    ap.add_argument('--out', required=True)
    ap.add_argument('--solution')
    ap.add_argument('--spring-curve', help='spring_curve JSON (toe_opt spring_curve --json)')
    ap.add_argument('--sweep')
    ap.add_argument('--experiment', help='study data directory (xlsx files)')
    ap.add_argument('--bag')
    ap.add_argument('--model-study', help='model_study JSON (toe_opt model_study --json; '
                    'its curve figures are taken from beside it)')
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    parts = []
    for arg, fn in ((args.solution, section_solution),
                    (args.spring_curve, section_spring_curve), (args.sweep, section_sweep),
                    (args.experiment, section_experiment), (args.bag, section_bag),
                    (args.model_study, section_model_study)):
        if not arg:
            continue
        print(f'report: {fn.__name__.replace("section_", "").replace("_", " ")} '
              f'({arg}) ...', flush=True)
        try:
            parts.append(fn(arg, args.out))
        except Exception as exc:                        # noqa: BLE001 - report, go on
            parts.append(f'<h2>{html.escape(fn.__name__)}</h2><p>could not be made: '
                         f'{html.escape(repr(exc))}</p>')
            print(f'report: {fn.__name__}: {exc}', file=sys.stderr)
    if not parts:
        print('report: nothing to report (give --solution, --spring-curve, --sweep, '
              '--experiment, --bag or --model-study)',
              file=sys.stderr)
        return 2
    page = (f'<!doctype html><html><head><meta charset="utf-8"><title>ToeTune report</title>'
            f'<style>{CSS}</style></head><body><h1>ToeTune report</h1><p>generated '
            f'{time.strftime("%Y-%m-%d %H:%M")}</p>' + ''.join(parts) + '</body></html>')
    path = os.path.join(args.out, 'index.html')
    write_text(path, page)
    print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
