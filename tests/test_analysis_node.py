"""The installed `gait_analysis analysis` executable, over ROS."""
import json
import sqlite3
import time

import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from toe_msgs.msg import GaitEvent, StrideTiming
from toe_msgs.srv import GetStatistics, RecordPreference

from gait_analysis.gait_event import GaitEvent as Ev
from gait_analysis.msg_convert import event_to_msg
from ros_helpers import Launched, RosClient, wait_for


@pytest.fixture
def client():
    c = RosClient('analysis_test_client')
    yield c
    c.close()


def _start(tmp_path, *extra):
    db = str(tmp_path / 'prefs.sqlite')
    node = Launched('gait_analysis', 'analysis', '--ros-args', '-p', f'db_path:={db}',
                    '-p', 'subject:=S7', '-p', 'condition:=0.98', *extra,
                    log_path=str(tmp_path / 'analysis.log'))
    return node, db


def _rec(client, subject, cond, score, update=False):
    return client.call(RecordPreference, '/gait_analysis/record_preference',
                       RecordPreference.Request(subject=subject, condition=cond, score=score,
                                                update=update))


def test_preferences_are_durable_and_validated(tmp_path, client):
    node, db = _start(tmp_path)
    try:
        r = _rec(client, 'S1', '0.98', 5)
        assert r.success, r.message
        bad = _rec(client, 'S1', '0.98', 3)
        assert not bad.success and 'update' in bad.message
        assert not _rec(client, 'S1', '0.98', 9).success
        assert not _rec(client, 'S1', '2.0', 3).success
        ok = _rec(client, 'S1', '0.98', 3, update=True)
        assert ok.success and ok.replaced
        node.kill()            # SIGKILL right after the acknowledgement
        assert sqlite3.connect(db).execute(
            "SELECT score FROM preference WHERE subject='S1' AND condition='0.98'"
        ).fetchone() == (3,)
    finally:
        node.stop()
    node, db = _start(tmp_path)              # restart on the same database
    try:
        again = _rec(client, 'S1', '0.98', 4)
        assert not again.success and 'already rated' in again.message
    finally:
        node.stop()


def test_stride_timing_from_live_events_and_statistics(tmp_path, client):
    node, _ = _start(tmp_path)
    got = []
    client.node.create_subscription(StrideTiming, '/gait_analysis/stride_timing', got.append, 10)
    pub = client.node.create_publisher(GaitEvent, '/gait_events/events', 10)
    try:
        assert wait_for(lambda: pub.get_subscription_count() > 0, 30), node.output()
        assert wait_for(lambda: client.node.count_publishers('/gait_analysis/stride_timing') > 0)
        time.sleep(0.5)   # let both endpoints finish matching before the burst
        for k in range(3):
            t0 = 10.0 + 1.2 * k
            for t, kind in ((t0, 'heel_strike'), (t0 + 0.35, 'heel_off'), (t0 + 0.72, 'toe_off')):
                pub.publish(event_to_msg(Ev(time_s=t, side='left', type=kind,
                                            source='force_plate')))
        pub.publish(event_to_msg(Ev(time_s=13.6, side='left', type='heel_strike')))
        bad = GaitEvent(side=7, type=GaitEvent.TOE_OFF)        # invalid side code
        pub.publish(bad)
        assert wait_for(lambda: len(got) >= 3, 20), node.output()
        s = got[0]
        assert (s.subject, s.condition, s.side) == ('S7', '0.98', GaitEvent.SIDE_LEFT)
        assert s.stride_time_s == pytest.approx(1.2, abs=1e-6)
        assert s.stance_time_s == pytest.approx(0.72, abs=1e-6)
        assert s.heel_off_percent == pytest.approx(100 * 0.35 / 1.2, abs=1e-4)
        # change the context at run time; a bad condition is refused
        cli_req = SetParameters.Request(parameters=[Parameter(
            name='condition', value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                   string_value='7.5'))])
        res = client.call(SetParameters, '/gait_analysis/set_parameters', cli_req)
        assert not res.results[0].successful
        for subj in ('A', 'B', 'C'):
            for c, score in zip(('0', '0.56', '0.98', '1.4', 'inf'), (2, 4, 5, 3, 1)):
                assert _rec(client, subj, c, score).success
        stats = client.call(GetStatistics, '/gait_analysis/get_statistics',
                            GetStatistics.Request())
        assert stats.success, stats.message
        data = json.loads(stats.json)
        timing = data['stride_timing']['S7/0.98']
        assert timing['stance_time_s']['n'] == 3
        assert timing['stance_time_s']['mean'] == pytest.approx(0.72, abs=1e-6)
        assert data['preference']['n_complete_subjects'] == 3
        assert 'paper_friedman_wilcoxon_bonferroni' in data['preference']
        assert node.alive()
        assert 'ignoring gait event' in node.output()
    finally:
        node.stop()
