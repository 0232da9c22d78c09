"""The HTML report as a person sees it: built by the real CLI, rendered by headless chromium.

Inputs are real outputs: the shipped 9-link reference solution, a spring curve written by
``toe_opt spring_curve`` (tests/fixtures/spring_curve_nominal.json) and the study data
fixture. The page must hold its statistics as HTML tables (not preformatted text), the
five-spring predictions and the model-vs-experiment comparison, and its screenshot must show
the figures (a blank or broken page is mostly white).
"""
import json
import os
import re
import shutil
import subprocess

import numpy as np
import pytest

from conftest import REPO_ROOT as REPO

FIX = os.path.join(REPO, 'tests', 'fixtures')
CURVE = os.path.join(FIX, 'spring_curve_nominal.json')
REF = os.path.join(REPO, 'ros_ws', 'src', 'toe_opt', 'toe_opt', 'data', 'reference',
                   '9link.json')


@pytest.fixture(scope='module')
def page(tmp_path_factory):
    out = tmp_path_factory.mktemp('report')
    r = subprocess.run([os.path.join(REPO, 'scripts', 'run'), 'gait_analysis', 'report',
                        '--out', str(out), '--solution', REF, '--spring-curve', CURVE,
                        '--experiment', os.path.join(FIX, 'toe_experiment')],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    with open(out / 'index.html', encoding='utf-8') as f:
        return out, f.read()


def test_page_has_tables_not_text_blocks(page):
    out, html = page
    assert '<pre>' not in html and 'could not be made' not in html
    assert html.count('<table>') >= 8
    for text in ('Which toe spring', 'Predictions for the five tested springs',
                 'Model trends against the experiment', 'Spatiotemporal parameters',
                 'Preference (1–5)', 'Friedman p', 'experiment rho'):
        assert text in html, text
    doc = json.load(open(CURVE))
    k = doc['optimum']['k_nm_per_deg']
    assert f'{k:.3f} Nm/deg' in html
    for src in re.findall(r'<img src="([^"]+)"', html):
        assert os.path.getsize(out / src) > 5000, src


@pytest.mark.skipif(shutil.which('chromium') is None,
                    reason='Debian chromium not installed (scripts/setup.sh installs it)')
def test_page_renders_in_headless_chromium(page, tmp_path):
    out, _ = page
    shot = tmp_path / 'page.png'
    cmd = ['chromium', '--headless', '--no-sandbox', '--disable-gpu', '--hide-scrollbars',
           f'--user-data-dir={tmp_path / "profile"}', f'--screenshot={shot}',
           '--window-size=1200,2400', f'file://{out / "index.html"}']
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and shot.exists(), r.stderr[-2000:]
    import matplotlib.image as mpimg
    img = mpimg.imread(str(shot))[..., :3]
    assert img.shape[0] == 2400 and img.shape[1] == 1200
    ink = np.mean(np.min(img, axis=2) < 0.85)       # share of pixels that are not near white
    assert ink > 0.04, f'page looks blank ({ink:.3f} of the pixels have ink)'
    # the figures are there: some rows hold long runs of non-grey colour (plots, not text)
    colour = np.ptp(img, axis=2) > 0.15
    assert colour.mean() > 0.002, 'no coloured figure pixels on the page'
