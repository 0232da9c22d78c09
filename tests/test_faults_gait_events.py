"""Bad-input and fault catalogue of the gait-event node (launched executable, real ROS).

Promises checked:
- a bad start-up parameter ends the node with exit 2 and one line, no traceback;
- offline mode exits non-zero with one line on a bag it cannot read;
- a run-time parameter change is applied (detectors restarted) or refused with the reason,
  never "set" and ignored;
- a replayed bag (stamps going back) is a new recording: events come again; an empty first
  marker frame does not silence the node;
- a stream of new plate names does not grow the node's state without bound.
"""
import os
import subprocess
import time

import pytest
from geometry_msgs.msg import Point, Vector3
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from toe_msgs.msg import ForcePlate, GaitEvent, MarkerFrame

from ros_helpers import REPO_ROOT, Launched, RosClient, wait_for

RUN = os.path.join(REPO_ROOT, 'scripts', 'run')
RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
NODE = '/gait_events'


@pytest.fixture(scope='module')
def client():
    c = RosClient('gait_events_faults_client')
    yield c
    c.close()


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    out = str(tmp_path_factory.mktemp('synth') / 'walk')
    r = subprocess.run([RUN, 'gait_analysis', 'synth_bag', '--model', '9link', '--steps', '6',
                        '--out', out], capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr
    return out


def _node(tmp_path, *params, name='node'):
    args = ['--ros-args']
    for p in params:
        args += ['-p', p]
    return Launched('gait_analysis', 'gait_events', *args,
                    log_path=str(tmp_path / f'{name}.log'))


@pytest.mark.parametrize('param,text', [
    ('plate_sides:=[plate_0=up]', "plate_sides entry 'plate_0=up'"),
    ('plate_sides:=[plate_0]', "plate_sides entry 'plate_0'"),
    ('threshold_n:=-5.0', 'threshold_n must be'),
    ('threshold_n:=.nan', 'threshold_n must be'),
    ('threshold_n:=1.0e9', 'threshold_n must be'),
    ('learn_s:=0.0', 'learn_s must be'),
    ('threshold_n:=abc', 'threshold_n'),
])
def test_bad_start_up_parameters_exit_2_with_one_line(tmp_path, param, text):
    n = _node(tmp_path, param)
    assert wait_for(lambda: not n.alive(), timeout=60)
    out = n.output()
    assert n.proc.returncode == 2, out
    assert 'Traceback' not in out and text in out, out


def test_offline_unreadable_bags_exit_non_zero(tmp_path, bag):
    cases = {'missing': str(tmp_path / 'nope')}
    broken = tmp_path / 'broken'
    broken.mkdir()
    for f in os.listdir(bag):
        data = open(os.path.join(bag, f), 'rb').read()
        open(broken / f, 'wb').write(data[:len(data) // 3] if f.endswith('.db3') else data)
    cases['truncated'] = str(broken)
    garbage = tmp_path / 'garbage'
    garbage.mkdir()
    (garbage / 'metadata.yaml').write_text('rosbag2_bagfile_information: [\n')
    cases['bad metadata'] = str(garbage)
    for what, path in cases.items():
        n = _node(tmp_path, f'bag:={path}', 'linger_s:=0.1', name=what.replace(' ', '_'))
        assert wait_for(lambda: not n.alive(), timeout=60), what
        out = n.output()
        assert n.proc.returncode == 2, (what, out)
        assert 'Traceback' not in out, (what, out)


def _set(client, **values):
    params = []
    for k, v in values.items():
        if isinstance(v, list):
            pv = ParameterValue(type=ParameterType.PARAMETER_STRING_ARRAY, string_array_value=v)
        elif isinstance(v, float):
            pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v)
        else:
            pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v)
        params.append(Parameter(name=k, value=pv))
    r = client.call(SetParameters, f'{NODE}/set_parameters',
                    SetParameters.Request(parameters=params))
    return r.results[0]


def test_live_node_parameters_replay_twice_and_bounded_plates(tmp_path, client, bag):
    got = []
    client.node.create_subscription(GaitEvent, '/gait_events/events', got.append, RELIABLE)
    n = _node(tmp_path, name='live')
    try:
        assert wait_for(lambda: 'live:' in n.output(), timeout=30), n.output()
        # parameters: applied, or refused with the reason
        bad = _set(client, plate_sides=['plate_0=up'])
        assert not bad.successful and 'PLATE=left' in bad.reason
        assert not _set(client, threshold_n=float('nan')).successful
        ro = _set(client, mocap_topic='/elsewhere')
        assert not ro.successful and 'start-up' in ro.reason
        assert _set(client, threshold_n=25.0).successful
        assert 'detectors restarted' in n.output()
        # an empty first frame, then the bag twice: the second replay is a new recording
        pub = client.node.create_publisher(MarkerFrame, '/mocap/markers', RELIABLE)
        assert wait_for(lambda: pub.get_subscription_count() > 0, timeout=10)
        pub.publish(MarkerFrame())
        counts = []
        for _ in range(2):
            before = len(got)
            r = subprocess.run([RUN, 'gait_analysis', 'replay', bag, '--rate', '4'],
                               capture_output=True, text=True, timeout=180)
            assert r.returncode == 0, r.stderr
            last, still = len(got), 0         # the node may lag the replay: wait until
            for _ in range(120):              # no event came for 3 s
                time.sleep(0.5)
                still = still + 1 if len(got) == last else 0
                last = len(got)
                if still >= 6:
                    break
            counts.append(len(got) - before)
        # the same events come again (before: none after the first replay; then, with one
        # restart for every source, a few were lost when the node lagged and served the
        # plates and markers out of time order: 94 events in a first 4x replay, 74-82 after)
        assert counts[0] >= 6 and counts[1] == counts[0], (counts, n.output())
        assert 'a new recording, marker detectors restarted' in n.output()
        assert 'a new recording, plate detector restarted' in n.output()
        # a stream of new plate names is bounded
        pp = client.node.create_publisher(ForcePlate, '/force_plates/plate_0', RELIABLE)
        assert wait_for(lambda: pp.get_subscription_count() > 0, timeout=10)
        for i in range(200):
            m = ForcePlate(plate_name=f'p{i}', force=Vector3(z=0.0),
                           center_of_pressure=Point())
            m.header.stamp.sec = 100 + i
            pp.publish(m)
        assert wait_for(lambda: 'more than 16 plate names' in n.output(), timeout=10)
        assert n.alive()
    finally:
        n.stop()
