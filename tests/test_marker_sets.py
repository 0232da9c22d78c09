"""Marker-set recognition: the heel, toe and pelvis markers under common naming conventions,
explicit overrides, and a clear error naming what is missing. Detection with no marker
options gives the same events whatever the convention, and says which markers it used."""
import os

import pytest

from gait_analysis.events.offline import DetectionConfig, detect_events
from gait_analysis.io.lab_data import MarkerData, read_mot, read_trc
from gait_analysis.io.marker_sets import MarkerSetError, recognise
from ros_helpers import REPO_ROOT

FIX = os.path.join(REPO_ROOT, 'tests', 'fixtures', 'opensim_walk')
TRC = os.path.join(FIX, 'subject01_walk1.trc')
MOT = os.path.join(FIX, 'subject01_walk1_grf.mot')

CASES = {
    'gait2392': (['R.Heel', 'R.Toe.Tip', 'L.Heel', 'L.Toe.Tip', 'V.Sacral', 'R.ASIS'],
                 ('R.Heel', 'R.Toe.Tip', 'L.Heel', 'L.Toe.Tip'), ('V.Sacral',)),
    'other OpenSim lab': (['R.Heel', 'R.Toe', 'R.MT5', 'L.Heel', 'L.Toe', 'R.ASIS', 'L.ASIS',
                           'R.PSIS', 'L.PSIS', 'S2'],
                          ('R.Heel', 'R.Toe', 'L.Heel', 'L.Toe'), ('S2',)),
    'Plug-in Gait': (['LHEE', 'LTOE', 'LANK', 'LASI', 'RASI', 'LPSI', 'RPSI', 'SACR', 'RHEE',
                      'RTOE'], ('RHEE', 'RTOE', 'LHEE', 'LTOE'), ('SACR',)),
    'subject prefix, PSIS pelvis': (['Jo:RHEE', 'Jo:RTOE', 'Jo:LHEE', 'Jo:LTOE', 'Jo:LPSI',
                                     'Jo:RPSI', 'Jo:LASI'],
                                    ('Jo:RHEE', 'Jo:RTOE', 'Jo:LHEE', 'Jo:LTOE'),
                                    ('Jo:RPSI', 'Jo:LPSI')),
    'underscores, ASIS pelvis, MT5 toe': (['R_Heel', 'L_Heel', 'R_MT5', 'L_MT5', 'R_ASIS',
                                           'L_ASIS'],
                                          ('R_Heel', 'R_MT5', 'L_Heel', 'L_MT5'),
                                          ('R_ASIS', 'L_ASIS')),
}


@pytest.mark.parametrize('case', list(CASES))
def test_recognised_conventions(case):
    names, (rh, rt, lh, lt), pelvis = CASES[case]
    c = recognise(names)
    assert (c.heel['right'], c.toe['right'], c.heel['left'], c.toe['left']) == (rh, rt, lh, lt)
    assert c.pelvis == pelvis and c.how == 'recognised'
    assert rh in c.describe() and pelvis[0] in c.describe()


def test_explicit_names_and_missing_markers_are_named():
    c = recognise(['R.Heel', 'R.Foot', 'L.Heel', 'L.Foot', 'S2'], toe='Foot')
    assert c.toe == {'right': 'R.Foot', 'left': 'L.Foot'} and c.how == 'explicit'
    c = recognise(['a', 'b', 'c', 'd', 'p'], heel='a,c', toe='b,d', pelvis=('p',))
    assert c.heel == {'right': 'a', 'left': 'c'} and c.pelvis == ('p',)
    with pytest.raises(MarkerSetError) as e:
        recognise(['LHEE', 'RHEE', 'LANK'])
    msg = str(e.value)
    assert 'right toe' in msg and 'left toe' in msg and 'pelvis' in msg and 'LANK' in msg
    with pytest.raises(MarkerSetError, match='right heel R.Nope'):
        recognise(['R.Heel', 'L.Heel'], heel='Nope')


def _renamed(m: MarkerData, mapping: dict) -> MarkerData:
    return MarkerData(m.t, m.frame, [mapping.get(n, n) for n in m.names], m.positions)


def test_detection_is_the_same_under_another_convention_and_says_which_markers():
    m, plates = read_trc(TRC), read_mot(MOT)
    base, w0 = detect_events(m, plates)
    assert any('markers (recognised): right heel R.Heel, toe R.Toe.Tip' in w for w in w0)
    pig = {'R.Heel': 'Sub:RHEE', 'L.Heel': 'Sub:LHEE', 'R.Toe.Tip': 'Sub:RTOE',
           'L.Toe.Tip': 'Sub:LTOE', 'V.Sacral': 'Sub:SACR', 'R.Toe.Lat': 'Sub:RMT5',
           'L.Toe.Lat': 'Sub:LMT5', 'R.Toe.Med': 'Sub:RMT1', 'L.Toe.Med': 'Sub:LMT1'}
    ev, w = detect_events(_renamed(m, pig), plates)
    assert [(e.time_s, e.side, e.type, e.source) for e in ev] == \
        [(e.time_s, e.side, e.type, e.source) for e in base]
    assert any('right heel Sub:RHEE, toe Sub:RTOE, MTP Sub:RMT5' in x for x in w)
    assert {e.source_id for e in ev if e.source == 'markers'} <= set(pig.values())
    # explicit names give the same as recognition
    ev2, _ = detect_events(m, plates, DetectionConfig(heel='Heel', toe='Toe.Tip',
                                                      pelvis=('V.Sacral',)))
    assert [e.time_s for e in ev2] == [e.time_s for e in base]
    # without usable markers: plate events still, and the reason
    ev3, w3 = detect_events(_renamed(m, {'R.Toe.Tip': 'x1', 'L.Toe.Tip': 'x2'}), plates,
                            DetectionConfig(plate_sides={'plate_0': 'right', 'plate_1': 'left'}))
    assert ev3 and all(e.source == 'force_plate' for e in ev3)
    assert any('markers not found: right toe' in x for x in w3)
