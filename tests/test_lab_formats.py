"""Lab file variants real labs write (TRC, MOT/STO), each from a small fixture
(tests/fixtures/formats, made by make_fixtures.py there): read correctly, or refused with one
error naming the line and the problem. The data is never read silently wrong."""
import os
import subprocess

import numpy as np
import pytest

from gait_analysis.io.lab_data import OPENSIM_TO_ROS, LabDataError, plate_side, read_mot, read_trc
from ros_helpers import REPO_ROOT

FIX = os.path.join(REPO_ROOT, 'tests', 'fixtures', 'formats')
NAMES = ['R.Heel', 'R.Toe', 'L.Heel']
F = 5
POS_MM = np.array([[[100 + 10 * f + 100 * m, 50 + m, 900 - 5 * f] for m in range(3)]
                   for f in range(F)], float)
WANT = POS_MM * 1e-3 @ OPENSIM_TO_ROS.T


@pytest.mark.parametrize('name', ['opensim_tabs.trc', 'repeated_tabs_crlf.trc',
                                  'cm_occluded_trailing.trc', 'rate_in_header_only.trc'])
def test_trc_variants_read_the_same_data(name):
    m = read_trc(os.path.join(FIX, name))
    assert m.names == NAMES
    np.testing.assert_allclose(m.t, np.arange(F) / 100.0, atol=1e-9)
    assert list(m.frame) == [1, 2, 3, 4, 5]
    want = WANT.copy()
    if name.startswith('cm_'):
        want[1, 1] = np.nan            # the occluded cells
        want[2, 2] = np.nan            # trailing cells left out
    np.testing.assert_allclose(m.positions, want, atol=1e-7)


@pytest.mark.parametrize('name,text', [
    ('bad_missing_middle_cell.trc', 'line 10: 10 cells do not line up with the 3 markers'),
    ('bad_nan_time.trc', 'frame 3: blank or non-finite time'),
    ('bad_blank_frame.trc', 'line 11: blank frame number'),
])
def test_malformed_trc_is_refused_naming_the_line(name, text):
    with pytest.raises(LabDataError, match=text):
        read_trc(os.path.join(FIX, name))


@pytest.mark.parametrize('name,plates', [
    ('numbered.mot', ['plate_0', 'plate_1']),
    ('per_foot_infix.mot', ['plate_left', 'plate_right']),
    ('per_foot_prefix.sto', ['plate_left', 'plate_right']),
])
def test_mot_column_namings(name, plates):
    got = read_mot(os.path.join(FIX, name))
    assert sorted(p.name for p in got) == plates
    for p in got:
        assert len(p.t) == 6 and np.isfinite(p.force).all()
        assert p.force[4, 2] > 500 and np.isnan(p.cop[0]).all()      # unloaded: no CoP
    if 'per_foot' in name:
        assert {plate_side(p.name) for p in got} == {'left', 'right'}


@pytest.mark.parametrize('name,text', [('bad_missing_cell.mot', 'line 11: 18 values for 19'),
                                       ('bad_text_cell.mot', "line 10: value 'abc'")])
def test_malformed_mot_is_refused_naming_the_line(name, text):
    with pytest.raises(LabDataError, match=text):
        read_mot(os.path.join(FIX, name))


def test_import_cli_gives_one_line_and_exit_2_on_a_malformed_file(tmp_path):
    r = subprocess.run([os.path.join(REPO_ROOT, 'scripts', 'run'), 'gait_analysis', 'import_trc',
                        os.path.join(FIX, 'bad_missing_middle_cell.trc'), '--out',
                        str(tmp_path / 'b')], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and 'Traceback' not in r.stderr, r.stderr
    assert 'line 10' in r.stderr and not (tmp_path / 'b').exists()
