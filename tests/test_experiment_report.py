"""`gait_analysis experiment_report` as a user runs it."""
import json
import os
import subprocess

from ros_helpers import REPO_ROOT

DATA = os.path.join(os.path.dirname(__file__), 'fixtures', 'toe_experiment')


def test_report_cli_writes_json_and_plots(tmp_path):
    out = tmp_path / 'exp.json'
    plots = tmp_path / 'plots'
    r = subprocess.run([os.path.join(REPO_ROOT, 'scripts', 'run'), 'gait_analysis',
                        'experiment_report', '--data', DATA, '--json', str(out),
                        '--plots', str(plots)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert '0 vs 0.98  p = 0.0092' in r.stdout
    data = json.loads(out.read_text())
    ho = data['spatiotemporal']['heel_off_fraction']
    assert set(ho) == {'total', 'group1_tall', 'group2_short'}
    assert set(ho['total']) == {'describe', 'paper_between_anova_tukey',
                                'within_rm_anova_paired_holm'}
    assert len(ho['total']['paper_between_anova_tukey']['pairwise']) == 10
    assert data['preference']['group2_short']['describe']['0']['mean'] == 4.3
    for name in ('fig6_spatiotemporal.png', 'fig7_heel_off.png', 'fig8_preference.png'):
        assert (plots / name).stat().st_size > 10_000


def test_report_cli_bad_directory_is_a_clear_error(tmp_path):
    r = subprocess.run([os.path.join(REPO_ROOT, 'scripts', 'run'), 'gait_analysis',
                        'experiment_report', '--data', str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and 'file not found' in r.stderr
