"""Figures of the model study: per variant, the model's stance-phase joint angles beside the
study's mean curves (one panel per joint, one colour per condition). Matplotlib, Agg, PNG."""
from __future__ import annotations

import os
import textwrap

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLOURS = {'0': 'tab:blue', '0.56': 'tab:orange', '0.98': 'tab:green', '1.4': 'tab:red',
           'inf': 'tab:purple'}
LABELS = {'hip': 'hip [deg] (+ flexion)', 'knee': 'knee [deg] (- flexion)',
          'ankle': 'ankle [deg] (+ dorsiflexion)', 'toe': 'toe [deg] (+ dorsiflexion)'}


def plot_stance_curves(variant: dict, study: dict, path: str, shape=('ankle',),
                       caption: str = '') -> str:
    """``variant``: a model-study JSON variant (points with ``stance_curves_deg``);
    ``study``: joint -> condition -> mean stance curve [deg]. Joints in ``shape`` are drawn
    with each curve's stance mean removed (their published zero is not the model's);
    ``caption``: the command and machine, printed under the title."""
    fig, axes = plt.subplots(2, 2, figsize=(9.6, 7.0), sharex=True)
    for ax, joint in zip(axes.ravel(), ('hip', 'knee', 'ankle', 'toe')):
        for p in variant['points']:
            c = p['condition']
            col = COLOURS.get(c, 'k')
            y = (p.get('stance_curves_deg') or {}).get(joint)
            s = (study.get(joint) or {}).get(c)
            for curve, style, who in ((y, '-', 'model'), (s, '--', 'study')):
                if curve is None:
                    continue
                v = np.asarray(curve, float)
                if joint in shape:
                    v = v - v.mean()
                ax.plot(np.linspace(0, 100, len(v)), v, style, color=col, lw=1.4,
                        label=f'{who} {c}')
        ax.set_ylabel(LABELS[joint] + (' - stance mean' if joint in shape else ''), fontsize=8)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel('stance [% from heel strike to toe-off]')
    handles, labels = axes[0, 0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc='lower center', ncol=5, fontsize=7)
    # a long command wraps instead of running off the page
    lines = [w for line in caption.splitlines() for w in textwrap.wrap(line, 150)]
    fig.suptitle(f'model study, variant {variant["name"]}: model (solid) against the study '
                 'mean (dashed) over stance' + ''.join(f'\n{x}' for x in lines), fontsize=8)
    fig.tight_layout(rect=(0, 0.08, 1, 0.96 - 0.018 * len(lines)))
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
