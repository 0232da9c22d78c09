"""Bad-input and fault catalogue of the analysis node (launched executable, real ROS).

Promises checked:
- a bad start-up value (unknown condition, a directory or another program's SQLite file as
  db_path) ends the node with exit 2 and one line; the foreign file is left untouched;
- parameters read at start-up refuse a run-time change with the reason;
- record_preference refuses an oversized subject; get_statistics with a subject counts only
  that subject's preferences.
"""
import json

import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from toe_msgs.srv import GetStatistics, RecordPreference

from ros_helpers import Launched, RosClient, wait_for

pytestmark = pytest.mark.slow
NODE = '/gait_analysis'


def _node(tmp_path, *params, name='node'):
    args = ['--ros-args']
    for p in params:
        args += ['-p', p]
    return Launched('gait_analysis', 'analysis', *args, log_path=str(tmp_path / f'{name}.log'))


@pytest.fixture(scope='module')
def client():
    c = RosClient('analysis_faults_client')
    yield c
    c.close()


def test_bad_start_up_values_exit_2_and_leave_foreign_files_alone(tmp_path, foreign_sqlite):
    bag = foreign_sqlite
    before = bag.read_bytes()
    cases = [(('condition:=banana', f'db_path:={tmp_path / "p.sqlite"}'),
              "unknown stiffness condition 'banana'"),
             ((f'db_path:={tmp_path}',), 'is a directory'),
             ((f'db_path:={bag}',), 'not a ToeTune preference database')]
    for i, (params, text) in enumerate(cases):
        n = _node(tmp_path, *params, name=f'bad{i}')
        assert wait_for(lambda: not n.alive(), timeout=60), n.output()
        out = n.output()
        assert n.proc.returncode == 2 and text in out and 'Traceback' not in out, out
    assert bag.read_bytes() == before
    assert not (tmp_path / 'walk_0.db3-wal').exists()


def test_run_time_parameters_and_oversized_or_filtered_requests(tmp_path, client):
    n = _node(tmp_path, f'db_path:={tmp_path / "prefs.sqlite"}', name='live')
    try:
        assert wait_for(lambda: 'preferences in' in n.output(), timeout=30), n.output()
        for name in ('db_path', 'events_topic', 'import_survey'):
            r = client.call(SetParameters, f'{NODE}/set_parameters', SetParameters.Request(
                parameters=[Parameter(name=name, value=ParameterValue(
                    type=ParameterType.PARAMETER_STRING, string_value='/tmp/x'))]))
            assert not r.results[0].successful and 'start-up' in r.results[0].reason, name
        big = client.call(RecordPreference, f'{NODE}/record_preference',
                          RecordPreference.Request(subject='x' * 100_000, condition='0.98',
                                                   score=3))
        assert not big.success and 'at most 64' in big.message
        for subj, cond in (('S1', '0.98'), ('S1', '0.56'), ('S2', '0.98')):
            ok = client.call(RecordPreference, f'{NODE}/record_preference',
                             RecordPreference.Request(subject=subj, condition=cond, score=4))
            assert ok.success, ok.message
        st = client.call(GetStatistics, f'{NODE}/get_statistics',
                         GetStatistics.Request(subject='S1'))
        assert st.success and json.loads(st.json)['preference']['n_records'] == 2
        st = client.call(GetStatistics, f'{NODE}/get_statistics', GetStatistics.Request())
        assert json.loads(st.json)['preference']['n_records'] == 3
        assert n.alive()
    finally:
        n.stop()
    assert (tmp_path / 'prefs.sqlite').stat().st_size < 1_000_000
