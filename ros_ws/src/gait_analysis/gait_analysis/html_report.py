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

from .html_tables import fmt as _fmt, img as _img, table as _table  # noqa: E402
from .json_safe import write_text  # noqa: E402
from .report_model_study import section_model_study  # noqa: E402
from .report_spring_curve import section_spring_curve  # noqa: E402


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
