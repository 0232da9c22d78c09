"""Condition comparisons, as the paper did them and as a within-subject design calls for.

Every function takes a long table (one row per subject and condition) and returns an
:class:`OmnibusResult` whose ``procedure`` says which analysis it is:

- ``paper_between_anova_tukey`` — one-way ANOVA across conditions and Tukey HSD post hoc,
  treating the conditions as independent groups (``scipy.stats.f_oneway``/``tukey_hsd``).
  This is how the paper's Table 5 p-values were computed.
- ``paper_friedman_wilcoxon_bonferroni`` — Friedman test, then Wilcoxon signed-rank tests
  for every pair, Bonferroni-corrected (``scipy.stats``). The paper's preference analysis.
- ``within_rm_anova_paired_holm`` — repeated-measures ANOVA with Mauchly's sphericity test
  and Greenhouse–Geisser correction, then paired t-tests, Holm-corrected (``pingouin``).
  What a within-subject design should use; not in the paper.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass, field

import numpy as np
import pandas as pd
from scipy import stats

from toe_study.conditions import CONDITIONS

PAPER_BETWEEN = 'paper_between_anova_tukey'
PAPER_NONPARAMETRIC = 'paper_friedman_wilcoxon_bonferroni'
WITHIN_RM = 'within_rm_anova_paired_holm'

DESCRIPTIONS = {
    PAPER_BETWEEN: 'one-way ANOVA + Tukey HSD, conditions as independent groups (paper method)',
    PAPER_NONPARAMETRIC: 'Friedman + pairwise Wilcoxon signed-rank, Bonferroni (paper method)',
    WITHIN_RM: 'repeated-measures ANOVA (Greenhouse-Geisser) + paired t-tests, Holm '
               '(within-subject; not in the paper)',
}


@dataclass
class Pairwise:
    """One post hoc contrast; ``p_value`` is already corrected for multiple comparisons."""

    a: str
    b: str
    p_value: float
    statistic: float
    mean_difference: float   # mean(b) - mean(a), in the parameter's units

    @property
    def significant(self) -> bool:
        return self.p_value < 0.05


@dataclass
class OmnibusResult:
    """An omnibus test over conditions and its post hoc contrasts."""

    procedure: str
    parameter: str
    group: str
    n_subjects: int
    statistic: float
    p_value: float
    pairwise: list[Pairwise] = field(default_factory=list)
    details: dict = field(default_factory=dict)

    @property
    def description(self) -> str:
        return DESCRIPTIONS[self.procedure]

    def p(self, a: str, b: str) -> float:
        """Corrected p-value of the contrast between conditions ``a`` and ``b``."""
        for c in self.pairwise:
            if {c.a, c.b} == {a, b}:
                return c.p_value
        raise KeyError((a, b))

    def significant_pairs(self, alpha: float = 0.05) -> list[tuple[str, str]]:
        return [(c.a, c.b) for c in self.pairwise if c.p_value < alpha]

    def to_dict(self) -> dict:
        d = asdict(self)
        d['description'] = self.description
        return d


def _wide(df: pd.DataFrame, value: str, conditions) -> pd.DataFrame:
    """Subjects x conditions matrix; checks for a complete, balanced, finite design."""
    missing = [c for c in ('subject', 'condition', value) if c not in df.columns]
    if missing:
        raise ValueError(f'table lacks columns {missing}')
    if df.duplicated(['subject', 'condition']).any():
        raise ValueError('more than one value per subject and condition')
    wide = df.pivot(index='subject', columns='condition', values=value)
    absent = [c for c in conditions if c not in wide.columns]
    if absent:
        raise ValueError(f'no data for conditions {absent}')
    wide = wide[list(conditions)].astype(float)
    if wide.isna().any().any():
        bad = wide.index[wide.isna().any(axis=1)].tolist()
        raise ValueError(f'unbalanced design or NaN: subjects {bad} lack a finite {value!r} '
                         'for some condition')
    if not np.isfinite(wide.to_numpy()).all():
        raise ValueError(f'non-finite {value!r} values')
    if len(wide) < 3:
        raise ValueError(f'need at least 3 subjects, got {len(wide)}')
    return wide


def between_anova_tukey(df: pd.DataFrame, value: str, group: str = 'total',
                        conditions=CONDITIONS) -> OmnibusResult:
    """Paper method: one-way ANOVA + Tukey HSD (``scipy.stats.tukey_hsd``)."""
    wide = _wide(df, value, conditions)
    samples = [wide[c].to_numpy() for c in conditions]
    f = stats.f_oneway(*samples)
    hsd = stats.tukey_hsd(*samples)
    pairs = [Pairwise(a, b, float(hsd.pvalue[i, j]), float(hsd.statistic[j, i]),
                      float(samples[j].mean() - samples[i].mean()))
             for (i, a), (j, b) in itertools.combinations(enumerate(conditions), 2)]
    return OmnibusResult(PAPER_BETWEEN, value, group, len(wide), float(f.statistic),
                         float(f.pvalue), pairs)


def friedman_wilcoxon(df: pd.DataFrame, value: str, group: str = 'total',
                      conditions=CONDITIONS) -> OmnibusResult:
    """Paper method: Friedman test, then Wilcoxon signed-rank per pair with Bonferroni.

    Wilcoxon uses scipy's default (``zero_method='wilcox'``; exact distribution when there
    are no ties or zero differences, normal approximation otherwise).
    """
    wide = _wide(df, value, conditions)
    fr = stats.friedmanchisquare(*[wide[c].to_numpy() for c in conditions])
    n_pairs = math.comb(len(conditions), 2)
    pairs = []
    for a, b in itertools.combinations(conditions, 2):
        d = wide[b].to_numpy() - wide[a].to_numpy()
        if np.all(d == 0):
            p, w = 1.0, float('nan')
        else:
            res = stats.wilcoxon(wide[a].to_numpy(), wide[b].to_numpy())
            p, w = float(res.pvalue), float(res.statistic)
        pairs.append(Pairwise(a, b, min(1.0, p * n_pairs), w, float(d.mean())))
    return OmnibusResult(PAPER_NONPARAMETRIC, value, group, len(wide), float(fr.statistic),
                         float(fr.pvalue), pairs, {'bonferroni_factor': n_pairs})


def rm_anova_paired(df: pd.DataFrame, value: str, group: str = 'total',
                    conditions=CONDITIONS) -> OmnibusResult:
    """Within-subject: RM-ANOVA with sphericity handling + Holm-corrected paired t-tests."""
    import pingouin as pg  # heavy import, only needed here

    wide = _wide(df, value, conditions)
    long = wide.reset_index().melt(id_vars='subject', var_name='condition', value_name=value)
    aov = pg.rm_anova(data=long, dv=value, within='condition', subject='subject',
                      correction=True, detailed=False)
    row = aov.iloc[0]
    details = {
        'F': float(row['F']),
        'p_uncorrected': float(row['p_unc']) if 'p_unc' in row else float(row['p-unc']),
        'epsilon_gg': float(row.get('eps', float('nan'))),
        'sphericity': bool(row.get('sphericity', True)),
        'mauchly_W': float(row.get('W_spher', row.get('W-spher', float('nan')))),
        'mauchly_p': float(row.get('p_spher', row.get('p-spher', float('nan')))),
    }
    p_gg = row.get('p_GG_corr', row.get('p-GG-corr', details['p_uncorrected']))
    post = pg.pairwise_tests(data=long, dv=value, within='condition', subject='subject',
                             parametric=True, padjust='holm')
    pcol = 'p_corr' if 'p_corr' in post.columns else 'p-corr'
    pairs = []
    for a, b in itertools.combinations(conditions, 2):
        hit = post[((post.A == a) & (post.B == b)) | ((post.A == b) & (post.B == a))].iloc[0]
        t = float(hit['T']) * (1 if hit.A == a else -1)
        pairs.append(Pairwise(a, b, float(hit[pcol]), t,
                              float((wide[b] - wide[a]).mean())))
    return OmnibusResult(WITHIN_RM, value, group, len(wide), details['F'], float(p_gg),
                         pairs, details)


def describe(df: pd.DataFrame, value: str, conditions=CONDITIONS) -> dict[str, dict]:
    """Mean, sample SD (ddof=1) and n of ``value`` per condition."""
    out = {}
    for c in conditions:
        x = df.loc[df.condition == c, value].astype(float).to_numpy()
        out[c] = {'mean': float(np.mean(x)) if len(x) else float('nan'),
                  'sd': float(np.std(x, ddof=1)) if len(x) > 1 else float('nan'),
                  'n': int(len(x))}
    return out
