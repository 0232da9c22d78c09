"""The installed `gait_analysis gait_events` executable: offline bag mode and live topics."""
import json
import math
import os
import subprocess
import time

import pytest
from geometry_msgs.msg import Point, Vector3
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from toe_msgs.msg import ForcePlate, GaitEvent, MarkerFrame

from gait_analysis.events.offline import detect_events
from gait_analysis.io.lab_data import read_mot, read_trc
from ros_helpers import REPO_ROOT, Launched, RosClient, wait_for

FIX = os.path.join(REPO_ROOT, 'tests', 'fixtures', 'opensim_walk')
TRC = os.path.join(FIX, 'subject01_walk1.trc')
MOT = os.path.join(FIX, 'subject01_walk1_grf.mot')
RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
TYPES = {0: 'heel_strike', 3: 'toe_off', 2: 'heel_off'}


@pytest.fixture
def client():
    c = RosClient('gait_events_test_client')
    yield c
    c.close()


def _stamp(msg, t):
    msg.header.stamp.sec = int(t)
    msg.header.stamp.nanosec = int(round((t - int(t)) * 1e9))


def test_offline_bag_mode_writes_and_publishes(tmp_path, client):
    bag = str(tmp_path / 'walk')
    r = subprocess.run([os.path.join(REPO_ROOT, 'scripts', 'run'), 'gait_analysis',
                        'import_trc', TRC, '--grf', MOT, '--out', bag],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    got = []
    client.node.create_subscription(GaitEvent, '/gait_events/events', got.append, RELIABLE)
    out = str(tmp_path / 'events.json')
    node = Launched('gait_analysis', 'gait_events', '--ros-args', '-p', f'bag:={bag}',
                    '-p', f'events_json:={out}', '-p', 'linger_s:=4.0',
                    '-p', f'events_bag:={tmp_path}/events_bag',
                    log_path=str(tmp_path / 'offline.log'))
    assert wait_for(lambda: not node.alive(), timeout=90), node.output()
    assert node.proc.returncode == 0, node.output()
    events = json.load(open(out))
    expected, _ = detect_events(read_trc(TRC), read_mot(MOT))
    assert len(events) == len(expected)
    assert [round(e['time_s'], 6) for e in events] == [round(e.time_s, 6) for e in expected]
    assert wait_for(lambda: len(got) == len(events), timeout=10), (len(got), len(events))
    node.stop()
    from rosbags.rosbag2 import Reader
    with Reader(str(tmp_path / 'events_bag')) as rd:
        assert [(c.topic, c.msgcount) for c in rd.connections] == [('/gait_events/events',
                                                                     len(events))]


def test_offline_bad_bag_is_reported(tmp_path):
    node = Launched('gait_analysis', 'gait_events', '--ros-args', '-p',
                    f'bag:={tmp_path}/missing', '-p', 'linger_s:=0.1',
                    log_path=str(tmp_path / 'bad.log'))
    assert wait_for(lambda: not node.alive(), timeout=60)
    assert 'cannot open bag' in node.output()


def test_live_topics_give_events_promptly_and_survive_bad_input(tmp_path, client):
    markers, plates = read_trc(TRC), read_mot(MOT)
    node = Launched('gait_analysis', 'gait_events', '--ros-args',
                    '-p', 'plate_sides:=[plate_0=right,plate_1=left]',
                    log_path=str(tmp_path / 'live.log'))
    got, arrival = [], []

    def on_event(msg):
        got.append(msg)
        arrival.append(time.perf_counter())

    client.node.create_subscription(GaitEvent, '/gait_events/events', on_event, RELIABLE)
    pub_m = client.node.create_publisher(MarkerFrame, '/mocap/markers', RELIABLE)
    pub_p = {p.name: client.node.create_publisher(ForcePlate, f'/force_plates/{p.name}',
                                                  RELIABLE) for p in plates}
    try:
        assert wait_for(lambda: pub_m.get_subscription_count() > 0 and all(
            pp.get_subscription_count() > 0 for pp in pub_p.values()), timeout=20)
        # interleave in time order, like a recording played back (about 10x real time)
        stream = [(t, 'm', i) for i, t in enumerate(markers.t)]
        for p in plates:
            stream += [(t, p.name, i) for i, t in enumerate(p.t)]
        stream.sort(key=lambda s: s[0])
        sent_at = {}
        for k, (t, what, i) in enumerate(stream):
            if what == 'm':
                msg = MarkerFrame(frame_number=int(markers.frame[i]),
                                  marker_names=list(markers.names),
                                  positions=[Point(x=float(a), y=float(b), z=float(c))
                                             for a, b, c in markers.positions[i]])
                _stamp(msg, float(t))
                pub_m.publish(msg)
            else:
                p = next(pp for pp in plates if pp.name == what)
                f, c = p.force[i], p.cop[i]
                msg = ForcePlate(plate_name=p.name, force=Vector3(x=f[0], y=f[1], z=f[2]),
                                 center_of_pressure=Point(x=float(c[0]), y=float(c[1]),
                                                          z=float(c[2])))
                _stamp(msg, float(t))
                pub_p[what].publish(msg)
                sent_at[(what, i)] = time.perf_counter()
            if k == 500:                       # bad input in the middle of the stream
                bad = ForcePlate(plate_name='plate_0', force=Vector3(x=0.0, y=0.0, z=math.nan))
                _stamp(bad, float(t))
                pub_p['plate_0'].publish(bad)
                back = ForcePlate(plate_name='plate_1', force=Vector3(x=0.0, y=0.0, z=500.0))
                _stamp(back, 0.0)
                pub_p['plate_1'].publish(back)            # a stamp going back in time
            if k % 40 == 0:
                time.sleep(0.004)
        expected, _ = detect_events(markers, plates)
        exp_fp = [e for e in expected if e.source == 'force_plate']
        assert wait_for(lambda: sum(m.source == GaitEvent.SOURCE_FORCE_PLATE for m in got)
                        >= len(exp_fp), timeout=20), node.output()
        live_fp = sorted((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.side, m.type)
                         for m in got if m.source == GaitEvent.SOURCE_FORCE_PLATE)
        want = sorted((e.time_s, 1 if e.side == 'right' else 0,
                       {'heel_strike': 0, 'toe_off': 3}[e.type]) for e in exp_fp)
        assert [w[1:] for w in live_fp] == [w[1:] for w in want]
        assert all(abs(a[0] - b[0]) < 1e-6 for a, b in zip(live_fp, want))
        # marker events arrive too (decided with the node's look-ahead)
        assert wait_for(lambda: any(m.source == GaitEvent.SOURCE_MARKERS for m in got),
                        timeout=20), node.output()
        assert node.alive()
        assert 'not after' in node.output()               # the stamp going back was logged
    finally:
        node.stop()
