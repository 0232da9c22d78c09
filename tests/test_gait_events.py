"""Gait events: lab files, bags, detection on the real trial and on synthetic truth, CLIs."""
import filecmp
import json
import os
import sqlite3
import subprocess

import numpy as np
import pytest
from rosbags.rosbag2 import Writer
from rosbags.typesys import Stores, get_typestore

from gait_analysis.io.bag_read import read_lab_bag
from gait_analysis.io.bag_types import BagError, typestore
from gait_analysis.io.bag_write import write_lab_bag
from gait_analysis.events.offline import DetectionConfig, detect_events, match_events, plate_contacts
from gait_analysis.io.lab_data import LabDataError, read_mot, read_trc
from gait_analysis.events.synthetic import synthesize
from ros_helpers import REPO_ROOT

FIX = os.path.join(REPO_ROOT, 'tests', 'fixtures', 'opensim_walk')
TRC = os.path.join(FIX, 'subject01_walk1.trc')
MOT = os.path.join(FIX, 'subject01_walk1_grf.mot')
FRAME_60HZ = 1 / 60.0


@pytest.fixture(scope='module')
def trial():
    return read_trc(TRC), read_mot(MOT)


def test_fixture_matches_shared(shared_dir):
    for name in ('subject01_walk1.trc', 'subject01_walk1_grf.mot'):
        assert filecmp.cmp(os.path.join(FIX, name),
                           os.path.join(shared_dir, 'data', 'opensim_walk', name), shallow=False)


def test_trc_and_mot_units_and_axes(trial):
    m, plates = trial
    assert m.positions.shape == (151, 41, 3) and abs(m.rate_hz - 60) < 2
    heel_r, heel_l = m.marker('R.Heel'), m.marker('L.Heel')
    # ROS frame: z up (heels 5-35 cm above the floor, in metres), y left
    assert 0.03 < np.nanmin(heel_r[:, 2]) < 0.08 and np.nanmax(heel_r[:, 2]) < 0.4
    assert np.nanmean(heel_r[:, 1]) < 0 < np.nanmean(heel_l[:, 1])
    assert 1.0 < np.nanmean(m.marker('V.Sacral')[:, 2]) < 1.2
    assert [p.name for p in plates] == ['plate_0', 'plate_1']
    for p in plates:
        assert 700 < p.force[:, 2].max() < 1000 and abs(p.rate_hz - 600) < 20
        assert np.isnan(p.cop[p.force[:, 2] <= 0]).all()
    with pytest.raises(LabDataError):
        read_mot(TRC)
    with pytest.raises(LabDataError):
        m.marker('Nose')


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_bag_round_trip(trial, tmp_path, storage):
    m, plates = trial
    bag = str(tmp_path / 'trial')
    counts = write_lab_bag(bag, m, plates, storage=storage)
    assert counts == {'/mocap/markers': 151, '/force_plates/plate_0': 1501,
                      '/force_plates/plate_1': 1501}
    lab = read_lab_bag(bag)
    assert lab.warnings == []
    assert lab.markers.names == m.names
    assert np.allclose(lab.markers.positions, m.positions, equal_nan=True)
    assert np.allclose(lab.markers.t, m.t, atol=1e-9)
    for a, b in zip(lab.plates, plates):
        assert a.name == b.name
        assert np.allclose(a.force, b.force) and np.allclose(a.cop, b.cop, equal_nan=True)


def test_bad_bags_give_clear_errors_or_warnings(trial, tmp_path):
    m, plates = trial
    # a wrong message type on the mocap topic
    store = get_typestore(Stores.ROS2_JAZZY)
    wrong = str(tmp_path / 'wrong')
    with Writer(wrong, version=9) as w:
        con = w.add_connection('/mocap/markers', 'std_msgs/msg/String', typestore=store)
        w.write(con, 1, store.serialize_cdr(store.types['std_msgs/msg/String'](data='x'),
                                            'std_msgs/msg/String'))
    with pytest.raises(BagError, match='expected toe_msgs/msg/MarkerFrame'):
        read_lab_bag(wrong)
    with pytest.raises(BagError, match='cannot open'):
        read_lab_bag(str(tmp_path / 'missing'))
    good = str(tmp_path / 'good')
    write_lab_bag(good, m, plates)
    with pytest.raises(BagError, match='not in the bag'):
        read_lab_bag(good, plate_topics=['/force_plates/plate_9'])
    # NaN markers and a NaN force sample
    m2 = type(m)(m.t.copy(), m.frame.copy(), list(m.names), m.positions.copy())
    m2.positions[20, 5] = np.nan
    p2 = plates[0]
    p2 = type(p2)(p2.name, p2.t, p2.force.copy(), p2.cop, p2.moment, p2.free_moment)
    p2.force[100] = np.nan
    odd = str(tmp_path / 'odd')
    write_lab_bag(odd, m2, [p2])
    lab = read_lab_bag(odd)
    text = ' '.join(lab.warnings)
    assert 'missing markers' in text and 'NaN force' in text
    # header stamps that go back (recorded in arrival order), and a dropped frame
    ts = typestore()
    MF = ts.types['toe_msgs/msg/MarkerFrame']
    H, T = ts.types['std_msgs/msg/Header'], ts.types['builtin_interfaces/msg/Time']
    P = ts.types['geometry_msgs/msg/Point']
    shuffled = str(tmp_path / 'shuffled')
    with Writer(shuffled, version=9) as w:
        con = w.add_connection('/mocap/markers', 'toe_msgs/msg/MarkerFrame', typestore=ts)
        for k, (stamp, frame) in enumerate([(0.00, 0), (0.02, 2), (0.01, 1), (0.03, 3),
                                            (0.05, 5)]):
            msg = MF(header=H(stamp=T(sec=0, nanosec=int(stamp * 1e9)), frame_id='lab'),
                     frame_number=frame, marker_names=['R.Heel'],
                     positions=[P(x=stamp, y=0.0, z=0.05)])
            w.write(con, k + 1, ts.serialize_cdr(msg, 'toe_msgs/msg/MarkerFrame'))
    lab = read_lab_bag(shuffled)
    text = ' '.join(lab.warnings)
    assert 'out-of-order' in text and '1 dropped frames' in text
    assert np.allclose(lab.markers.t, [0, 0.01, 0.02, 0.03, 0.05])
    assert np.allclose(lab.markers.positions[:, 0, 0], lab.markers.t)
    # a truncated (corrupt) storage file
    db = [f for f in os.listdir(good) if f.endswith('.db3')][0]
    path = os.path.join(good, db)
    with open(path, 'r+b') as f:
        f.truncate(os.path.getsize(path) // 3)
    try:
        lab = read_lab_bag(good)
        assert lab.warnings, 'a truncated bag must be reported'
    except BagError as exc:
        assert 'bag' in str(exc)
    except sqlite3.DatabaseError:                       # pragma: no cover - must be wrapped
        pytest.fail('sqlite error leaked out of read_lab_bag')


def test_real_trial_plate_and_kinematic_events_agree(trial):
    m, plates = trial
    events, warnings = detect_events(m, plates)
    fp = [e for e in events if e.source == 'force_plate']
    kin = [e for e in events if e.source == 'markers']
    # both plates give heel strikes and toe-offs, each assigned to its own foot
    for side, plate in (('right', 'plate_0'), ('left', 'plate_1')):
        kinds = {e.type for e in fp if e.side == side}
        assert kinds == {'heel_strike', 'toe_off'}, side
        assert all(e.source_id == plate for e in fp if e.side == side)
    inside = [e for e in fp if m.t[0] < e.time_s < m.t[-1]]
    n, hits, errors = match_events(inside, kin, FRAME_60HZ)
    assert len(inside) == 8 and len(errors) == n     # every plate event inside the marker data
    assert hits / n >= 0.98, np.round(np.array(errors) * 1e3, 1)
    assert any(e.type == 'heel_off' for e in kin)


def _synthetic(model='9link', **kw):
    from toe_opt.model.gait_domains import domains_for
    from toe_opt.solutions.reference import load_reference
    from toe_opt.model.walker import Walker
    sol = load_reference(model)
    return synthesize(sol, Walker(sol.params), [d.contacts for d in domains_for(model)], **kw)


@pytest.fixture(scope='module')
def synth():
    rec = _synthetic(steps=8)
    events, _ = detect_events(rec.markers, rec.plates)
    return rec, events


def _errors(rec, events, source, kind, tol):
    ref = [e for e in rec.truth if e.type == kind and e.source_id != 'heel_lift']
    test = [e for e in events if e.source == source and e.type == kind]
    n, hits, err = match_events(ref, test, tol)
    return n, hits, np.abs(np.array(err))


def test_synthetic_force_plate_events_within_2ms(synth):
    rec, events = synth
    for kind in ('heel_strike', 'toe_off'):
        n, hits, err = _errors(rec, events, 'force_plate', kind, 0.002)
        assert len(err) >= n - 1 and np.median(err) <= 0.002, (kind, err)


@pytest.mark.parametrize('rate', [60.0, 100.0, 120.0, 200.0])
def test_synthetic_marker_events_match_the_plates(rate):
    """Marker-only heel strikes and toe-offs against the plates' (20 N) on the walker's gait,
    which lands with an impact from a 1 cm clearance and lifts its toe from rest (unlike the
    shared human trial: a soft landing, a toe that rolls down before it lifts). Heel strikes
    all within a marker frame; toe-offs all but one per rate (this seed: one of seven 11.7 ms
    off at 100 Hz, one 6.2 ms off at 200 Hz); no bias above 10 ms."""
    rec = _synthetic(steps=8, marker_rate_hz=rate, seed=int(rate))
    plates = [e for e in detect_events(rec.markers, rec.plates)[0]
              if e.source == 'force_plate']
    markers_only, warnings = detect_events(rec.markers, [])
    for kind, n_plate, misses in (('heel_strike', 8, 0), ('toe_off', 7, 1)):
        ref = [e for e in plates if e.type == kind]
        n, hits, err = match_events(ref, markers_only, 1 / rate)
        ms = np.round(np.array(err) * 1e3, 1)
        assert n == n_plate and len(err) == n, (kind, warnings)
        assert hits >= n - misses, (kind, ms)
        assert abs(np.mean(err)) <= 0.010, (kind, ms)


def test_synthetic_heel_off_within_a_frame(synth):
    """Against the time the heel leaves the ground ('heel_lift'): the walker's heel rests
    unloaded on the ground for a few ms after its contact force ends ('domain'), which no
    marker can see."""
    rec, events = synth
    lift = [e for e in rec.truth if e.type == 'heel_off' and e.source_id == 'heel_lift']
    release = [e for e in rec.truth if e.type == 'heel_off' and e.source_id == 'domain']
    assert len(lift) == len(release) >= 7
    gap = np.array([a.time_s - b.time_s for a, b in zip(lift, release)])
    assert np.all((gap > 0.002) & (gap < 0.04)), gap
    test = [e for e in events if e.source == 'markers' and e.type == 'heel_off']
    n, hits, err = match_events(lift, test, 0.01)
    assert len(err) == n, (n, len(err))           # stances cut by the recording's ends too
    assert np.median(np.abs(err)) <= 0.01, err


def test_plate_contact_hysteresis_merges_dips():
    from gait_analysis.io.lab_data import PlateData
    t = np.arange(0, 1, 0.001)
    fz = np.where((t > 0.1) & (t < 0.7), 600.0, 0.0)
    fz[(t > 0.4) & (t < 0.42)] = 10.0                # a 20 ms dip below threshold
    p = PlateData('p', t, np.stack([0 * t, 0 * t, fz], 1), np.full((len(t), 3), np.nan))
    c = plate_contacts(p, DetectionConfig())
    assert len(c) == 1 and abs(c[0][0] - 0.1005) < 1e-3 and abs(c[0][1] - 0.6995) < 1e-3


def _run(*args, timeout=120):
    return subprocess.run([os.path.join(REPO_ROOT, 'scripts', 'run'), *args],
                          capture_output=True, text=True, timeout=timeout)


def test_import_and_detect_cli(tmp_path):
    bag = str(tmp_path / 'walk')
    r = _run('gait_analysis', 'import_trc', TRC, '--grf', MOT, '--out', bag)
    assert r.returncode == 0, r.stderr
    assert '/force_plates/plate_0: 1501 messages' in r.stdout
    out = str(tmp_path / 'events.json')
    ev_bag = str(tmp_path / 'events_bag')
    r = _run('gait_analysis', 'detect_events', bag, '--json', out, '--csv',
             str(tmp_path / 'events.csv'), '--events-bag', ev_bag)
    assert r.returncode == 0, r.stderr
    events = json.load(open(out))
    assert events and all({'side', 'type', 'time_s', 'source'} <= set(e) for e in events)
    # the events bag holds the same events, as toe_msgs/GaitEvent stamped at their times
    from rosbags.rosbag2 import Reader
    ts = typestore()
    with Reader(ev_bag) as rd:
        assert [c.topic for c in rd.connections] == ['/gait_events/events']
        msgs = [ts.deserialize_cdr(d, c.msgtype) for c, _, d in rd.messages()]
    G = ts.types['toe_msgs/msg/GaitEvent']
    assert len(msgs) == len(events)
    for m, e in zip(msgs, events):
        assert abs(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 - e['time_s']) < 1e-9
        assert m.type == getattr(G, e['type'].upper()) and m.source_id == e['source_id']
    assert {e['source'] for e in events} == {'force_plate', 'markers'}
    assert open(tmp_path / 'events.csv').readline().startswith('time_s,side,type')
    markers_only = str(tmp_path / 'markers_only')
    assert _run('gait_analysis', 'import_trc', TRC, '--out', markers_only).returncode == 0
    r = _run('gait_analysis', 'detect_events', markers_only, '--json', out)
    assert r.returncode == 0 and {e['source'] for e in json.load(open(out))} == {'markers'}
    r = _run('gait_analysis', 'detect_events', str(tmp_path / 'nope'))
    assert r.returncode == 2 and 'cannot open bag' in r.stderr


def test_synth_bag_cli_writes_bag_and_truth(tmp_path):
    bag, truth = str(tmp_path / 'synth'), str(tmp_path / 'truth.json')
    r = _run('gait_analysis', 'synth_bag', '--model', '7link', '--steps', '4', '--out', bag,
             '--truth', truth, '--storage', 'mcap')
    assert r.returncode == 0, r.stderr
    lab = read_lab_bag(bag)
    assert lab.markers.rate_hz == pytest.approx(100, rel=1e-3)
    assert [p.name for p in lab.plates] == ['plate_0', 'plate_1']
    assert lab.plates[0].rate_hz == pytest.approx(1000, rel=1e-3)
    ev = json.load(open(truth))
    assert {e['source'] for e in ev} == {'simulation'}
    assert {'heel_strike', 'toe_off', 'heel_off'} <= {e['type'] for e in ev}


def test_sources_are_merged_before_strides():
    from gait_analysis.gait_event import GaitEvent
    from gait_analysis.study.spatiotemporal import merge_sources, strides
    ev = []
    for k in range(3):
        t0 = 1.2 * k
        ev += [GaitEvent(t0, 'right', 'heel_strike', 'force_plate'),
               GaitEvent(t0 + 0.007, 'right', 'heel_strike', 'markers'),
               GaitEvent(t0 + 0.3, 'right', 'heel_off', 'markers'),
               GaitEvent(t0 + 0.7, 'right', 'toe_off', 'force_plate'),
               GaitEvent(t0 + 0.69, 'right', 'toe_off', 'markers')]
    merged = merge_sources(ev)
    assert len(merged) == 9
    assert {e.source for e in merged if e.type != 'heel_off'} == {'force_plate'}
    st = strides(ev)
    assert len(st) == 2
    assert all(abs(s.stance_time_s - 0.7) < 1e-9 and abs(s.stride_time_s - 1.2) < 1e-9
               for s in st)


def test_levels_are_learnt_from_the_trial_noise():
    """The touch-down / lift levels follow the trial's own marker noise (4 sigma, at least
    1 mm); an explicit value wins."""
    from gait_analysis.events.offline import learn_thresholds, zeni_events, _stances
    for noise, low in ((0.0005, 0.002), (0.0001, 0.001)):
        rec = _synthetic(steps=6, marker_noise_m=noise)
        m = rec.markers
        cfg = DetectionConfig(heel='Heel', toe='Toe.Tip', pelvis=('V.Sacral',))
        st = _stances(zeni_events(m, 'right', cfg, []), 'right', 'markers')
        lv = learn_thresholds(m.t, m.marker('R.Heel')[:, 2], m.marker('R.Toe.Tip')[:, 2], st,
                              m.rate_hz, cfg)
        assert 0.8 * noise < lv.noise_m < 1.6 * noise      # the gait's own curvature adds
        assert lv.low_m == pytest.approx(low, rel=0.35)
        assert lv.high_m == pytest.approx(2.5 * lv.low_m)
        assert 0.1 < lv.impact_speed_m_s < 0.4          # 15 % of the ~1.3 m/s heel descent
    fixed = learn_thresholds(m.t, m.marker('R.Heel')[:, 2], m.marker('R.Toe.Tip')[:, 2], st,
                             m.rate_hz, DetectionConfig(heel_rise_low_m=0.003))
    assert fixed.low_m == 0.003


def test_fast_median_is_numpys_to_the_bit():
    """signals.median (used per stance) returns exactly np.median: odd and even lengths,
    wide scales, NaN in -> NaN out, empty -> NaN."""
    from gait_analysis.events.signals import median
    rng = np.random.default_rng(7)
    for n in list(range(1, 30)) + [100, 1001]:
        for scale in (1e-4, 1.0, 1e4):
            x = rng.normal(size=n) * scale
            assert median(x) == float(np.median(x)), n
    assert median(np.array([3.0, 1.0])) == 2.0
    assert np.isnan(median(np.array([1.0, np.nan, 2.0]))) and np.isnan(median(np.array([])))


def test_stance_samples_are_marked_by_search_not_by_scanning():
    """learn_thresholds' in-stance mask from searchsorted equals the per-stance comparison
    (overlapping, open-ended, single-sample and empty stances)."""
    from gait_analysis.events.offline import learn_thresholds
    t = np.linspace(0.0, 10.0, 1001)
    z = 0.05 + 1e-4 * np.sin(37.0 * t)
    stances = [(float('nan'), 0.5), (1.0, 2.0), (1.5, 3.0), (5.0, 5.0), (6.2, 6.1),
               (9.5, float('nan'))]
    lv = learn_thresholds(t, z, z, stances, 100.0, DetectionConfig())
    inside = np.zeros(len(t), bool)
    for a, b in stances:
        a = t[0] if not np.isfinite(a) else a
        b = t[-1] if not np.isfinite(b) else b
        inside |= (t >= a) & (t <= b)
    from gait_analysis.events.signals import noise_sigma
    cuts = np.flatnonzero(np.diff(inside.astype(int))) + 1
    runs = [r for r, m in zip(np.split(z, cuts), np.split(inside, cuts)) if m[0] and len(r) > 6]
    assert lv.noise_m == pytest.approx(float(np.median([noise_sigma(r) for r in runs])),
                                       rel=1e-12)


def test_window_medians_are_median_to_the_bit():
    """signals.window_medians (plateau levels, one call per stance) equals median() of each
    window: odd and even widths, NaN in a window -> NaN for that window only."""
    from gait_analysis.events.signals import median, window_medians
    rng = np.random.default_rng(3)
    x = rng.normal(size=200) * 1e-3 + 0.05
    x[57] = np.nan
    for width in (3, 4, 10, 11, 24):
        starts = np.array([0, 5, 50, 56, 120, 200 - width])
        got = window_medians(x, starts, width)
        want = [median(x[s:s + width]) for s in starts]
        assert [repr(float(v)) for v in got] == [repr(v) for v in want], width


def _die_in_child(x):
    import multiprocessing
    if multiprocessing.parent_process() is not None:
        os._exit(3)                              # the child dies without an answer
    return x + 1


def _raise_in_child(x):
    import multiprocessing
    if multiprocessing.parent_process() is not None:
        raise MemoryError('child only')
    return x * 2


@pytest.fixture
def forkable(monkeypatch):
    """The pytest process runs a server thread of pytest-rerunfailures (a socket loop that
    holds no lock a detection child needs): forking is allowed beside it here."""
    from gait_analysis.events import forked
    monkeypatch.setattr(forked, '_only_thread', lambda: True)
    if not forked.can_fork():
        pytest.skip('no fork on this platform or one core')


def test_beside_runs_in_a_child_and_falls_back_to_the_caller(forkable):
    """forked.Beside: the value from a forked child; a child that dies or raises is
    answered by the same call in the caller (the serial answer, never a lost result)."""
    from gait_analysis.events.forked import Beside
    b = Beside(os.getpid)
    assert b.result() != os.getpid() and b.ran_in_child
    for fn, want in ((_die_in_child, 4), (_raise_in_child, 6)):
        b = Beside(fn, 3)
        assert b.result() == want and not b.ran_in_child


def test_two_workers_give_the_serial_events(trial, forkable, monkeypatch):
    """detect_events(workers=2) (the left foot in a forked child) returns the serial events
    and warnings, in the same order, on the real trial and on a synthetic one."""
    import gait_analysis.events.offline as offline
    monkeypatch.setattr(offline, 'PARALLEL_MIN_FRAMES', 0)     # these trials are short
    started = []

    class Spy(offline.Beside):
        def result(self):
            value = super().result()
            started.append(self.ran_in_child)
            return value
    monkeypatch.setattr(offline, 'Beside', Spy)
    rec = _synthetic(steps=4)
    for markers, plates in (trial, (rec.markers, rec.plates), (rec.markers, [])):
        serial = detect_events(markers, plates)
        assert detect_events(markers, plates, workers=2) == serial
        assert any(e.source == 'markers' and e.side == 'left' for e in serial[0])
    assert started == [True, True, True]


def test_no_fork_beside_other_threads(trial):
    """With another Python thread running (a node's executor), nothing is forked: the call
    runs in the caller, with the same answer."""
    import threading
    from gait_analysis.events.forked import Beside, can_fork
    stop = threading.Event()
    other = threading.Thread(target=stop.wait, daemon=True)
    other.start()
    try:
        assert not can_fork()
        b = Beside(os.getpid)
        assert b.result() == os.getpid() and not b.ran_in_child
        assert detect_events(*trial, workers=2) == detect_events(*trial)
    finally:
        stop.set()


def test_noise_sigmas_are_noise_sigma_to_the_bit():
    """signals.noise_sigmas (the learnt levels' per-stance noise, in one call) equals
    noise_sigma of each run: runs with a missing sample, too short, odd and even lengths."""
    from gait_analysis.events.signals import noise_sigma, noise_sigmas
    rng = np.random.default_rng(5)
    z = 0.05 + 1e-3 * np.sin(np.arange(600) / 9.0) + rng.normal(0, 3e-4, 600)
    z[130] = np.nan
    runs = [(0, 40), (40, 81), (120, 160), (200, 205), (300, 307), (400, 599), (590, 600)]
    got = noise_sigmas(z, runs)
    want = [noise_sigma(z[a:b]) for a, b in runs]
    assert [repr(float(v)) for v in got] == [repr(float(v)) for v in want]
    assert np.isfinite(got[2]) and np.isnan(got[3])         # a gap is skipped, not fatal


def test_a_cancelled_child_is_stopped(forkable):
    """Beside.cancel (the caller failed before asking for the answer) stops the child."""
    import time
    from gait_analysis.events.forked import Beside
    b = Beside(time.sleep, 30)
    proc = b._proc
    assert proc is not None and proc.is_alive()
    b.cancel()
    assert not proc.is_alive()
