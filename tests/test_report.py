"""The HTML report gathers a solve, a sweep, the experiment analysis and a bag's events."""
import json
import os
import subprocess

from gait_analysis.io.bag_write import write_lab_bag
from gait_analysis.io.lab_data import read_mot, read_trc
from ros_helpers import REPO_ROOT

FIX = os.path.join(REPO_ROOT, 'tests', 'fixtures')
REF = os.path.join(REPO_ROOT, 'ros_ws', 'src', 'toe_opt', 'toe_opt', 'data', 'reference',
                   '9link.json')


def test_report_page_links_existing_figures(tmp_path):
    bag = str(tmp_path / 'walk')
    write_lab_bag(bag, read_trc(os.path.join(FIX, 'opensim_walk', 'subject01_walk1.trc')),
                  read_mot(os.path.join(FIX, 'opensim_walk', 'subject01_walk1_grf.mot')))
    sweep = tmp_path / 'sweep.json'
    pt = dict(height_m=1.83, mass_kg=80.0, converged=True, status='Solve_Succeeded',
              iterations=0, solve_time_s=0.1, cost=0.03, step_length_m=0.6, speed_m_s=0.86,
              step_time_s=0.7, push_off_nm_per_deg=0.01, warm_from=None, role='nominal',
              label='')
    sweep.write_text(json.dumps({'model': '9link', 'points': [pt, dict(pt, height_m=1.7,
                                                                       role='height')],
                                 'n_points': 2, 'n_converged': 2, 'workers': 1,
                                 'wall_time_s': 1.0,
                                 'sensitivity': {'height': {'cost': 0.1}, 'mass': {}}}))
    out = tmp_path / 'report'
    r = subprocess.run([os.path.join(REPO_ROOT, 'scripts', 'run'), 'gait_analysis', 'report',
                        '--out', str(out), '--solution', REF, '--sweep', str(sweep),
                        '--experiment', os.path.join(FIX, 'toe_experiment'), '--bag', bag],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    page = (out / 'index.html').read_text()
    for title in ('Step optimisation: 9link', 'Sweep: 2/2 converged', 'Human experiment',
                  'Gait events', 'contact sequence', '<td>paper</td>'):
        assert title in page, title
    assert 'could not be made' not in page, page[:3000]
    import re
    imgs = re.findall(r'<img src="([^"]+)"', page)
    assert len(imgs) >= 5
    for rel in imgs:
        assert (out / rel).stat().st_size > 5000, rel


def test_report_shows_the_model_study(tmp_path):
    """The model-study section: points, scoreboard, joint curves, ranking, per subject, and
    the curve figure written beside the JSON by toe_opt's plotting function."""
    import numpy as np
    from toe_opt.model_study_plots import plot_stance_curves
    conds = ['0', '0.56', '0.98', '1.4', 'inf']
    curve = {j: list(np.sin(np.linspace(0, 3, 51)) * 20) for j in ('hip', 'knee', 'ankle', 'toe')}
    points = [dict(condition=c, verified=c in ('0.56', '0.98'), sequence='paper', cost=2.5,
                   stance_pct_gait_cycle=70.0, heel_off_pct_gait_cycle=48.6, stance_time_s=1.0,
                   step_length_m=0.7, peak_toe_angle_deg=40.0,
                   active_bounds=['max acceleration 300 rad/s^2 (l_mtp)'],
                   stance_curves_deg=curve,
                   sequences_tried={'paper': {'cost': 2.5, 'verified': c in ('0.56', '0.98'),
                                              'converged': True},
                                    'coincident': {'cost': 2.1, 'verified': False,
                                                   'converged': c != '0'}}) for c in conds]
    fit = {'r2': 0.5, 'rms_deg': 4.0, 'r2_shape': 0.7, 'rms_shape_deg': 3.0}
    variant = {'name': 'speed-effort', 'reason': 'because', 'points': points,
               'sequences': ['paper', 'coincident'],
               'scoreboard': [{'quantity': 'stance_pct_gait_cycle', 'group': 'Total',
                               'model': [70.0] * 5, 'study': [60.0] * 5, 'error': [10.0] * 5,
                               'model_rho': None, 'study_rho': 0.9, 'agree': False}],
               'curve_scores': [{'joint': 'ankle', 'group': 'Total', 'scored': 'r2_shape',
                                 'per_condition': {'0.98': fit}, 'mean_r2': 0.7,
                                 'meets_target': True}],
               'ranking': [{'group': 'Total', 'model_ranking': ['0.56', '0.98'],
                            'preference_ranking': ['0.98', '0', '0.56', '1.4', 'inf'],
                            'rho': 0.5}]}
    doc = {'machine': '2 x Test CPU', 'nodes_per_domain': 11, 'variants': [variant],
           'per_subject': [{'name': 'speed-effort', 'subjects': [
               {'subject': 3, 'height_m': 1.7, 'mass_kg': 60.0, 'recommended': '0.98',
                'k_star_nm_per_deg': 0.4,
                'points': {'0.98': {'cost': 2.1, 'verified': True, 'converged': True}}}],
               'agreement': {'hits': 1, 'n': 1, 'hit_rate': 1.0, 'chance_hit_rate': 0.2}}]}
    js = tmp_path / 'ms.json'
    js.write_text(json.dumps(doc))
    plot_stance_curves(variant, {'hip': {'0.98': curve['hip']}}, str(tmp_path / 'ms_curves_speed-effort.png'))
    out = tmp_path / 'report'
    r = subprocess.run([os.path.join(REPO_ROOT, 'scripts', 'run'), 'gait_analysis', 'report',
                        '--out', str(out), '--model-study', str(js)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    page = (out / 'index.html').read_text()
    for text in ('The model against the study', 'Variant speed-effort', '2 x Test CPU',
                 'max acceleration 300 rad/s^2 (l_mtp)', 'trend agrees', 'r2_shape',
                 '0.98: 0.70', 'by mean preference', 'Per subject, variant speed-effort',
                 '1/1 = 1.00 (chance 0.20)', 'ms_curves_speed-effort.png',
                 'contact sequences tried: paper, coincident', '2.1000 (not converged)',
                 '2.1000 (converged, not verified)', '2.5000 (verified)'):
        assert text in page, text
    assert (out / 'ms_curves_speed-effort.png').stat().st_size > 20000
    assert 'could not be made' not in page
