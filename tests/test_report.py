"""The HTML report gathers a solve, a sweep, the experiment analysis and a bag's events."""
import json
import os
import subprocess

from gait_analysis.io.bag_io import write_lab_bag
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
                  'Gait events'):
        assert title in page, title
    assert 'could not be made' not in page, page[:3000]
    import re
    imgs = re.findall(r'<img src="([^"]+)"', page)
    assert len(imgs) >= 5
    for rel in imgs:
        assert (out / rel).stat().st_size > 5000, rel
