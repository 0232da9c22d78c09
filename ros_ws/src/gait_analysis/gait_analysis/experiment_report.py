"""Reproduce the study's statistics from its published data: tables, p-values, box plots.

``ros2 run gait_analysis experiment_report --data DIR --json OUT --plots DIR``

For every spatiotemporal parameter and group (total, median-height groups) it reports the
mean ± SD per condition, the paper's between-subjects ANOVA + Tukey HSD and the
within-subject RM-ANOVA + Holm-corrected paired t-tests; for the preference scores the paper's
Friedman + Wilcoxon/Bonferroni per group. Each result names its procedure.
"""
from __future__ import annotations

import argparse
import os
import sys

import pandas as pd

from .study import statistics as st
from toe_study.conditions import CONDITIONS, display
from .json_safe import write_json
from toe_study.study_data import GROUP_SHORT, GROUP_TALL, StudyData, StudyDataError, load_study

GROUPS = ('total', GROUP_TALL, GROUP_SHORT)
GROUP_TITLES = {'total': 'Total', GROUP_TALL: 'Group 1 (taller half)',
                GROUP_SHORT: 'Group 2 (shorter half)'}
PARAMETERS = {  # column -> (title, unit, scale for display)
    'stance_time_s': ('Stance time', 's', 1.0),
    'swing_time_s': ('Swing time', 's', 1.0),
    'stride_length_m': ('Stride length', 'm', 1.0),
    'walking_time_s': ('Walking time', 's', 1.0),
    'speed_m_s': ('Walking speed', 'm/s', 1.0),
    'heel_off_fraction': ('Heel-off timing', '% gait cycle', 100.0),
}


def _subset(df: pd.DataFrame, group: str) -> pd.DataFrame:
    return df if group == 'total' else df[df.group == group]


def analyse(study: StudyData, progress=None) -> dict:
    """All tables and tests as a JSON-ready dict; ``progress(text)`` is told each parameter
    before its tests (they take seconds)."""
    out: dict = {'conditions': list(CONDITIONS),
                 'groups': {g: sorted(int(s) for s in _subset(study.subjects, g).subject)
                            for g in GROUPS},
                 'group_definition': 'median split by height (10 tallest vs 10 shortest)',
                 'procedures': st.DESCRIPTIONS,
                 'spatiotemporal': {}, 'preference': {}}
    for col in PARAMETERS:
        if progress:
            progress(col)
        per_group = {}
        for g in GROUPS:
            d = _subset(study.spatiotemporal, g)
            per_group[g] = {
                'describe': st.describe(d, col),
                st.PAPER_BETWEEN: st.between_anova_tukey(d, col, g).to_dict(),
                st.WITHIN_RM: st.rm_anova_paired(d, col, g).to_dict(),
            }
        out['spatiotemporal'][col] = per_group
    for g in GROUPS:
        d = _subset(study.preference, g)
        out['preference'][g] = {
            'describe': st.describe(d, 'score'),
            st.PAPER_NONPARAMETRIC: st.friedman_wilcoxon(d, 'score', g).to_dict(),
        }
    return out


def _stars(p: float) -> str:
    return '***' if p < 0.001 else '**' if p < 0.01 else '*' if p < 0.05 else ''


def _boxes(ax, df: pd.DataFrame, col: str, scale: float, pairs: list[dict], title: str,
           unit: str) -> None:
    data = [df.loc[df.condition == c, col].to_numpy() * scale for c in CONDITIONS]
    ax.boxplot(data, tick_labels=[display(c).replace(' Nm/deg', '') for c in CONDITIONS])
    for i, x in enumerate(data, start=1):
        ax.plot([i] * len(x), x, '.', color='0.4', ms=3)
    top = max(max(x) for x in data)
    span = top - min(min(x) for x in data) or 1.0
    level = top + 0.05 * span
    for p in pairs:
        if p['p_value'] < 0.05:
            i, j = CONDITIONS.index(p['a']) + 1, CONDITIONS.index(p['b']) + 1
            ax.plot([i, i, j, j], [level, level + 0.02 * span, level + 0.02 * span, level],
                    color='k', lw=0.8)
            ax.text((i + j) / 2, level + 0.02 * span, _stars(p['p_value']), ha='center',
                    va='bottom', fontsize=7)
            level += 0.08 * span
    ax.set_title(title, fontsize=9)
    ax.set_xlabel('toe stiffness [Nm/deg]', fontsize=8)
    ax.set_ylabel(unit, fontsize=8)
    ax.tick_params(labelsize=7)


def plot(study: StudyData, result: dict, plots_dir: str) -> list[str]:
    """Box plots like the paper's Figs. 6-8 (asterisks: paper-method significant pairs)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    os.makedirs(plots_dir, exist_ok=True)
    paths = []

    def panels(axes, groups, table, col, pairs_of, title, unit, scale=1.0):
        """One box-plot panel per group; ``pairs_of(g)`` gives that group's contrasts."""
        for ax, g in zip(axes, groups):
            _boxes(ax, _subset(table, g), col, scale, pairs_of(g), f'{GROUP_TITLES[g]}: {title}',
                   unit)

    def save(fig, name, title):
        fig.suptitle(title)
        fig.tight_layout()
        paths.append(os.path.join(plots_dir, name))
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)

    def tukey(col):
        return lambda g: result['spatiotemporal'][col][g][st.PAPER_BETWEEN]['pairwise']

    spat_cols = [c for c in PARAMETERS if c != 'heel_off_fraction']
    fig, axes = plt.subplots(len(GROUPS), len(spat_cols), figsize=(3 * len(spat_cols), 8.5))
    for c, col in enumerate(spat_cols):
        title, unit, scale = PARAMETERS[col]
        panels(axes[:, c], GROUPS, study.spatiotemporal, col, tukey(col), title, unit, scale)
    save(fig, 'fig6_spatiotemporal.png',
         'Spatiotemporal parameters (* Tukey HSD p<0.05, paper method)')

    fig, axes = plt.subplots(1, len(GROUPS), figsize=(12, 4))
    title, unit, scale = PARAMETERS['heel_off_fraction']
    panels(axes, GROUPS, study.spatiotemporal, 'heel_off_fraction', tukey('heel_off_fraction'),
           title, unit, scale)
    save(fig, 'fig7_heel_off.png', 'Heel-off timing (* Tukey HSD p<0.05, paper method / Table 5)')

    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    panels(axes, (GROUP_TALL, GROUP_SHORT), study.preference, 'score',
           lambda g: result['preference'][g][st.PAPER_NONPARAMETRIC]['pairwise'],
           'preference', 'score (1-5)')
    save(fig, 'fig8_preference.png', 'Preference (* Wilcoxon signed-rank, Bonferroni p<0.05)')
    return paths


def print_summary(result: dict, file=sys.stdout) -> None:
    print('Heel-off timing, Tukey HSD p-values (paper method, cf. Table 5)', file=file)
    for g in GROUPS:
        r = result['spatiotemporal']['heel_off_fraction'][g][st.PAPER_BETWEEN]
        print(f'  {GROUP_TITLES[g]}:', file=file)
        for p in r['pairwise']:
            print(f'    {p["a"]:>4} vs {p["b"]:<4}  p = {p["p_value"]:.4f} {_stars(p["p_value"])}',
                  file=file)
    print('Preference, mean ± SD (Friedman + Wilcoxon/Bonferroni significant pairs)', file=file)
    for g in (GROUP_TALL, GROUP_SHORT):
        d = result['preference'][g]
        desc = ', '.join(f'{c}: {v["mean"]:.1f} ± {v["sd"]:.3f}' for c, v in d['describe'].items())
        sig = [(p['a'], p['b'], round(p['p_value'], 4))
               for p in d[st.PAPER_NONPARAMETRIC]['pairwise'] if p['p_value'] < 0.05]
        print(f'  {GROUP_TITLES[g]}: {desc}\n    significant: {sig}', file=file)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='experiment_report', description=__doc__.splitlines()[0])
    ap.add_argument('--data', required=True, help='study data directory (the xlsx files)')
    ap.add_argument('--json', help='write all results to this JSON file')
    ap.add_argument('--plots', help='write box plots (PNG) into this directory')
    args = ap.parse_args(argv)
    try:
        study = load_study(args.data)
        result = analyse(study)
    except (StudyDataError, ValueError) as exc:
        print(f'experiment_report: error: {exc}', file=sys.stderr)
        return 2
    print_summary(result)
    if args.json:
        write_json(args.json, result)
        print(f'wrote {args.json}')
    if args.plots:
        for p in plot(study, result, args.plots):
            print(f'wrote {p}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
