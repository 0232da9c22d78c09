"""The report's spring-curve section: J(k) with k*, the predictions for the five tested
springs, and the model's trends beside the experiment's (``toe_opt spring_curve --json``).
Stiffness shown in Nm/deg (labelled), N m/rad beside k*."""
from __future__ import annotations

import html
import json
import os

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .html_tables import fmt as _fmt, img as _img, table as _table  # noqa: E402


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
