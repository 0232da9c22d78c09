"""Reproduce the paper's statistics from its published per-subject data."""
import filecmp
import os

import numpy as np
import pandas as pd
import pytest

from gait_analysis.study import statistics as st
from toe_study.study_data import (GROUP_SHORT, GROUP_TALL, StudyDataError, load_preferences,
                                      load_spatiotemporal, load_study)

HERE = os.path.dirname(__file__)
DATA = os.path.join(HERE, 'fixtures', 'toe_experiment')
C = ('0', '0.56', '0.98', '1.4', 'inf')

# Paper, Table 5 (heel-off timing, pairwise p-values; '< .0001' given as 0.0).
TABLE5 = {
    'total': [0.1102, 0.0092, 0.0044, 0.0, 0.8878, 0.7764, 0.0029, 0.9993, 0.0459, 0.0823],
    GROUP_TALL: [0.0307, 0.0128, 0.0020, 0.0, 0.9973, 0.8637, 0.1356, 0.9666, 0.2545, 0.6207],
    GROUP_SHORT: [0.7666, 0.2621, 0.2987, 0.0013, 0.9058, 0.9312, 0.0361, 1.0000, 0.2367, 0.2055],
}
PAIRS = [(a, b) for i, a in enumerate(C) for b in C[i + 1:]]


@pytest.fixture(scope='module')
def study():
    return load_study(DATA)


def _group(df, g):
    return df if g == 'total' else df[df.group == g]


def test_fixture_copies_equal_shared_originals(shared_dir):
    src = os.path.join(shared_dir, 'data', 'toe_experiment')
    toe = [os.path.join('Toe', n) for n in sorted(os.listdir(os.path.join(DATA, 'Toe')))]
    assert len(toe) == 4
    angles = [os.path.join(j, n) for j in ('Hip', 'Knee', 'Ankle')
              for n in sorted(os.listdir(os.path.join(DATA, j)))]
    assert len(angles) == 15
    for name in ('01. Preference.xlsx', '02. Time_data_summary.xlsx', *toe, *angles):
        assert filecmp.cmp(os.path.join(src, name), os.path.join(DATA, name), shallow=False)


def test_median_height_split(study):
    s = study.subjects
    assert len(s) == 20 and (s.group == GROUP_TALL).sum() == 10
    assert s[s.group == GROUP_TALL].height_m.min() > s[s.group == GROUP_SHORT].height_m.max()
    assert s.height_m.between(1.5, 1.9).all() and s.mass_kg.between(35, 100).all()


@pytest.mark.parametrize('group', list(TABLE5))
def test_table5_heel_off_tukey_p_values(study, group):
    r = st.between_anova_tukey(_group(study.spatiotemporal, group), 'heel_off_fraction', group)
    assert r.procedure == st.PAPER_BETWEEN and r.n_subjects == (20 if group == 'total' else 10)
    for (a, b), expected in zip(PAIRS, TABLE5[group]):
        p = r.p(a, b)
        if expected == 0.0:
            assert p < 1e-4, (a, b, p)
        elif (group, a, b) == (GROUP_TALL, '0.56', 'inf'):
            # Computed 0.135650; the paper prints 0.1356 (truncated, not rounded).
            assert p == pytest.approx(0.13565, abs=1e-5)
        else:
            assert round(p, 4) == expected, (a, b, p)


def test_within_subject_heel_off_differs_from_paper_method(study):
    paper = st.between_anova_tukey(study.spatiotemporal, 'heel_off_fraction')
    rm = st.rm_anova_paired(study.spatiotemporal, 'heel_off_fraction')
    assert rm.procedure == st.WITHIN_RM and 'not in the paper' in rm.description
    assert rm.details['sphericity'] is False          # Mauchly rejects sphericity here
    assert 0.2 < rm.details['epsilon_gg'] < 0.5
    assert rm.p_value < 0.001
    # paired tests see the 0 vs 0.56 Nm/deg difference that the between-subjects HSD misses
    assert paper.p('0', '0.56') > 0.05 and rm.p('0', '0.56') < 0.05


@pytest.mark.parametrize('group, expected', [
    ('total', {('0', '0.56'), ('0', '1.4'), ('0', 'inf')}),
    (GROUP_TALL, {('0', 'inf')}),
    (GROUP_SHORT, {('0', '1.4'), ('0', 'inf')}),
])
def test_stance_time_significance_pattern(study, group, expected):
    r = st.between_anova_tukey(_group(study.spatiotemporal, group), 'stance_time_s', group)
    assert set(r.significant_pairs()) == expected
    d = st.describe(_group(study.spatiotemporal, group), 'stance_time_s')
    assert all(d['0']['mean'] < d[c]['mean'] for c in C[1:])   # 0 Nm/deg: shortest stance


@pytest.mark.parametrize('group, means, sds', [
    (GROUP_TALL, [2.9, 3.9, 4.3, 3.4, 1.7], [1.197, 0.316, 0.823, 0.843, 0.483]),
    (GROUP_SHORT, [4.3, 3.1, 3.5, 2.8, 1.6], [0.949, 0.738, 0.527, 0.421, 0.966]),
])
def test_preference_means_and_sd(study, group, means, sds):
    d = st.describe(_group(study.preference, group), 'score')
    assert [round(d[c]['mean'], 1) for c in C] == means
    # the paper prints 0.421 for 0.4216 (truncation); 0.5e-3 rounding otherwise
    assert np.allclose([d[c]['sd'] for c in C], sds, atol=1e-3)


def test_preference_friedman_wilcoxon_bonferroni(study):
    tall = st.friedman_wilcoxon(_group(study.preference, GROUP_TALL), 'score', GROUP_TALL)
    short = st.friedman_wilcoxon(_group(study.preference, GROUP_SHORT), 'score', GROUP_SHORT)
    assert tall.p_value < 0.001 and short.p_value < 0.001
    # Group 2: exactly the paper's statement (only 0.98 > inf)
    assert short.significant_pairs() == [('0.98', 'inf')]
    # Group 1: the paper's two contrasts are found, plus 0 vs 0.98 and 1.4 vs inf
    assert {('0.56', 'inf'), ('0.98', 'inf')} <= set(tall.significant_pairs())
    assert set(tall.significant_pairs()) == {('0.56', 'inf'), ('0.98', 'inf'), ('0', '0.98'),
                                             ('1.4', 'inf')}
    assert tall.p('0.98', 'inf') == pytest.approx(0.0195, abs=1e-4)   # exact: 2/1024*10


def test_bad_inputs_get_clear_errors(tmp_path, study):
    with pytest.raises(StudyDataError, match='file not found'):
        load_study(str(tmp_path))
    with pytest.raises(StudyDataError, match="sheet 'nope'"):
        load_preferences(os.path.join(DATA, '01. Preference.xlsx'), sheet='nope')
    # missing column
    t = pd.read_excel(os.path.join(DATA, '02. Time_data_summary.xlsx'), sheet_name='Total')
    bad = tmp_path / 'missing.xlsx'
    t.drop(columns=['HeelOff_Timing']).to_excel(bad, sheet_name='Total', index=False)
    with pytest.raises(StudyDataError, match='missing columns'):
        load_spatiotemporal(str(bad), 20)
    # unbalanced design
    unb = tmp_path / 'unbalanced.xlsx'
    t.drop(index=[3]).to_excel(unb, sheet_name='Total', index=False)
    with pytest.raises(StudyDataError, match='unbalanced'):
        load_spatiotemporal(str(unb), 20)
    # NaN value
    nan = tmp_path / 'nan.xlsx'
    t2 = t.copy()
    t2.loc[5, 'Left_Stance_Time_MEAN'] = np.nan
    t2.to_excel(nan, sheet_name='Total', index=False)
    with pytest.raises(StudyDataError, match='rows \\[7\\]'):
        load_spatiotemporal(str(nan), 20)
    # statistics refuse an incomplete long table
    partial = study.spatiotemporal.drop(index=[0])
    with pytest.raises(ValueError, match='unbalanced design or NaN'):
        st.between_anova_tukey(partial, 'stance_time_s')
