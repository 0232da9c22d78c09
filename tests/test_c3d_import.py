"""C3D import (ezc3d): a file written here with known markers and one force platform."""
import os
import subprocess

import numpy as np
import pytest

ezc3d = pytest.importorskip('ezc3d')
from ezc3d import ezc3d as swig  # noqa: E402

from gait_analysis.io.bag_read import read_lab_bag  # noqa: E402
from gait_analysis.events.offline import DetectionConfig, detect_events  # noqa: E402
from gait_analysis.import_cli import read_c3d  # noqa: E402
from ros_helpers import REPO_ROOT  # noqa: E402

RATE, ARATE, N = 100.0, 1000.0, 100          # 1 s of markers; analogs 10 per frame
ON, OFF = 0.2, 0.65                          # plate loaded [s]


def _param(c, group, name, values, ints=False):
    c.add_parameter(group, name, [0.0])
    p = c['parameters'][group][name]
    if ints:
        p['type'] = swig.INT
    p['value'] = np.asarray(values, int if ints else float)


def _write_c3d(path):
    """Markers in mm (right heel and toe walking along x over the plate, left foot 0.3 m to
    the side); plate 1 (type 2: Fx Fy Fz Mx My Mz in N / N mm) loaded 700 N between ON and OFF,
    as the plate's reaction (Fz negative) the way many systems store it."""
    c = ezc3d.c3d()
    names = ['R.Heel', 'R.Toe.Tip', 'L.Heel', 'L.Toe.Tip', 'V.Sacral']
    c['parameters']['POINT']['RATE']['value'] = [RATE]
    c['parameters']['POINT']['LABELS']['value'] = names
    c['parameters']['POINT']['UNITS']['value'] = ['mm']
    t = np.arange(N) / RATE
    pts = np.ones((4, len(names), N))
    for k, (dx, y) in enumerate([(0, -100), (200, -100), (300, 100), (500, 100), (100, 0)]):
        pts[0, k] = 1000 * t + dx
        pts[1, k] = y
        pts[2, k] = 900 if k == 4 else 50
    pts[:3, 2, 40] = np.nan                                 # occluded in one frame
    c['parameters']['ANALOG']['RATE']['value'] = [ARATE]
    c['parameters']['ANALOG']['LABELS']['value'] = ['Fx1', 'Fy1', 'Fz1', 'Mx1', 'My1', 'Mz1']
    ta = np.arange(N * 10) / ARATE
    an = np.zeros((1, 6, len(ta)))
    loaded = (ta >= ON) & (ta < OFF)
    an[0, 2, loaded] = -700.0                               # reaction: -z
    an[0, 3, loaded] = -700.0 * -100.0                      # Mx = Fz * y_cop (y = -100 mm)
    an[0, 4, loaded] = 700.0 * 250.0                        # My = -Fz * x_cop (x = 250 mm)
    c['data']['analogs'] = an
    c['data']['points'] = pts
    _param(c, 'FORCE_PLATFORM', 'USED', [1], ints=True)
    _param(c, 'FORCE_PLATFORM', 'TYPE', [2], ints=True)
    _param(c, 'FORCE_PLATFORM', 'ZERO', [1, 0], ints=True)
    _param(c, 'FORCE_PLATFORM', 'CHANNEL', [[1], [2], [3], [4], [5], [6]], ints=True)
    _param(c, 'FORCE_PLATFORM', 'CORNERS', np.array(
        [[600, 0, 0, 600], [200, 200, -200, -200], [0, 0, 0, 0]], float)[:, :, None])
    _param(c, 'FORCE_PLATFORM', 'ORIGIN', [[0.0], [0.0], [0.0]])
    c.write(path)


def test_read_c3d_units_sign_and_events(tmp_path):
    path = str(tmp_path / 'walk.c3d')
    _write_c3d(path)
    markers, plates = read_c3d(path)
    assert markers.names[:2] == ['R.Heel', 'R.Toe.Tip'] and abs(markers.rate_hz - RATE) < 1e-6
    heel = markers.marker('R.Heel')
    assert np.allclose(heel[10], [0.1, -0.1, 0.05])                 # mm -> m, Z up kept
    assert np.isnan(markers.marker('L.Heel')[40]).all()             # the gap stays a gap
    (p,) = plates
    assert abs(p.rate_hz - ARATE) < 1e-6
    on = (p.t >= ON + 0.01) & (p.t < OFF - 0.01)
    assert np.allclose(p.force[on, 2], 700.0) and np.allclose(p.force[~((p.t >= ON) & (
        p.t < OFF)), 2], 0.0)                                       # applied load is +z
    raw = ezc3d.c3d(path, extract_forceplat_data=True)['data']['platform'][0]
    assert raw['unit_position'] == 'mm' and raw['unit_moment'] == 'Nmm'
    assert np.allclose(p.cop[on], np.asarray(raw['center_of_pressure']).T[on] / 1000)  # m
    assert abs(p.cop[on, 1].mean() + 0.1) < 1e-6                   # under the right foot
    assert np.isnan(p.cop[p.t < ON - 0.01]).all()
    # N mm -> N m, with the sign of the force (the file stores the reaction)
    assert np.allclose(p.moment[on], -np.asarray(raw['moment']).T[on] / 1000)
    assert np.abs(p.moment[on]).max() > 1.0
    events, _ = detect_events(markers, plates, DetectionConfig())
    fp = {(e.side, e.type): e.time_s for e in events if e.source == 'force_plate'}
    # contact assigned to the right foot (the markers nearest the centre of pressure)
    assert set(fp) == {('right', 'heel_strike'), ('right', 'toe_off')}
    assert abs(fp['right', 'heel_strike'] - ON) < 2e-3 and abs(fp['right', 'toe_off'] - OFF) < 2e-3


def test_import_c3d_cli_writes_a_lab_bag(tmp_path):
    path = str(tmp_path / 'walk.c3d')
    _write_c3d(path)
    out = str(tmp_path / 'bag')
    r = subprocess.run([os.path.join(REPO_ROOT, 'scripts', 'run'), 'gait_analysis', 'import_c3d',
                        path, '--out', out, '--storage', 'mcap'], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert '/force_plates/plate_0: 1000 messages' in r.stdout
    lab = read_lab_bag(out)
    assert lab.markers.positions.shape == (N, 5, 3) and len(lab.plates) == 1
    assert any('missing markers' in w for w in lab.warnings)
    r = subprocess.run([os.path.join(REPO_ROOT, 'scripts', 'run'), 'gait_analysis', 'import_c3d',
                        str(tmp_path / 'none.c3d'), '--out', str(tmp_path / 'b2')],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and 'cannot read' in r.stderr
