"""Bad-input and fault catalogue of the optimizer node (launched executable, real ROS).

Each test states the promise it checks:
- a bad start-up parameter or file ends the node with exit 2 and one line, no traceback;
- a killed solver process never leaves accepted work hanging: its goal ends, the solver is
  restarted, and later work completes;
- a goal's options (mesh) never carry over to later requests;
- one goal at a time: a second goal is rejected while one runs, so no cancel is lost;
- with use_sim_time and no /clock the node keeps answering and reporting;
- a run-time damping change is republished on the latched topics; height_m / mass_kg report
  the subject being served and cannot be "set" to something the node does not do.
"""
import os
import signal
import subprocess
import threading
import time

import pytest
from action_msgs.msg import GoalStatus
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.action import ActionClient
from toe_msgs.action import OptimizeStiffness
from toe_msgs.msg import StiffnessSchedule, Subject
from toe_msgs.srv import GetStiffness, SetSubject

from ros_helpers import Latest, Launched, RosClient, wait_for

pytestmark = pytest.mark.slow
NODE = '/toe_optimizer'


@pytest.fixture(scope='module')
def client():
    c = RosClient('optimizer_faults_client')
    yield c
    c.close()


def _start(tmp_path, *params, name=None):
    args = ['--ros-args', '-p', f'cache_dir:={tmp_path / "cache"}']
    if name:                  # a second node beside the module's own: its own name
        args += ['-r', f'__node:={name}']
    for p in params:
        args += ['-p', p]
    return Launched('toe_opt', 'optimizer', *args, log_path=str(tmp_path / 'node.log'))


def _children(pid: int) -> list[int]:
    out = subprocess.run(['pgrep', '-P', str(pid)], capture_output=True, text=True).stdout
    return [int(x) for x in out.split()]


def _subject(h, m):
    return Subject(height_m=h, mass_kg=m)


@pytest.mark.parametrize('param,text', [
    ('damping_nm_s_per_rad:=-3.0', 'damping_nm_s_per_rad must be'),
    ('spring_catalogue:=/etc/passwd', 'spring catalogue /etc/passwd'),
    ('spring_catalogue:=MALFORMED', 'spring catalogue'),
    ('spring_catalogue:=NOKEY', 'needs name and stiffness'),
    ('events_topic:=bad_topic!', "events_topic 'bad_topic!' is not a valid topic name"),
    ('mass_kg:=abc', 'mass_kg'),
    ('toe_model:=springy', 'unknown toe model'),
])
def test_bad_start_up_input_is_one_line_and_exit_2(tmp_path, param, text):
    if 'MALFORMED' in param:
        (tmp_path / 'bad.yaml').write_text('springs: [\n')
        param = f'spring_catalogue:={tmp_path / "bad.yaml"}'
    if 'NOKEY' in param:
        (tmp_path / 'nokey.yaml').write_text('springs:\n  - {name: 2T}\n')
        param = f'spring_catalogue:={tmp_path / "nokey.yaml"}'
    n = _start(tmp_path, param)
    assert wait_for(lambda: not n.alive(), timeout=60)
    out = n.output()
    assert n.proc.returncode == 2, out
    assert 'Traceback' not in out and text in out, out
    errors = [ln for ln in out.splitlines() if 'toe_optimizer: error:' in ln]
    assert len(errors) == 1, out


@pytest.fixture(scope='module')
def node(tmp_path_factory, client):
    tmp = tmp_path_factory.mktemp('faults')
    n = _start(tmp)                       # nominal subject: answered by the shipped references
    sched = Latest(client, StiffnessSchedule, f'{NODE}/stiffness_schedule')
    try:
        assert wait_for(lambda: sched.msgs, timeout=60), n.output()
        yield n, sched
    finally:
        n.stop()


def _goal(client, node=NODE, **kw):
    ac = ActionClient(client.node, OptimizeStiffness, f'{node}/optimize')
    assert ac.wait_for_server(timeout_sec=10)
    feedback = []
    fut = client.on_executor(ac.send_goal_async, OptimizeStiffness.Goal(**kw),
                             feedback_callback=lambda fb: feedback.append(fb.feedback))
    assert wait_for(fut.done, timeout=30)
    return ac, fut.result(), feedback


def _result(client, gh, timeout=60):
    done = threading.Event()
    rfut = client.on_executor(gh.get_result_async)
    rfut.add_done_callback(lambda _: done.set())
    assert done.wait(timeout), 'no goal result'
    return rfut.result()


def test_goal_mesh_does_not_leak_and_second_goal_is_rejected(node, client):
    n, _ = node
    _, a, fb = _goal(client, subject=_subject(1.75, 80.0), model='9link', nodes_per_domain=13)
    assert a.accepted
    _, b, _ = _goal(client, subject=_subject(1.76, 80.0), model='9link')
    assert not b.accepted                            # one goal at a time
    assert wait_for(lambda: fb, timeout=180), n.output()
    cf = client.on_executor(a.cancel_goal_async)
    assert wait_for(cf.done, timeout=10)
    res = _result(client, a)
    assert res.status == GoalStatus.STATUS_CANCELED
    # the nominal subject on the node's own mesh is still answered from the cache
    r = client.call(SetSubject, f'{NODE}/set_subject',
                    SetSubject.Request(subject=_subject(1.83, 80.0)))
    assert r.success and r.cached, r.message
    _, c, _ = _goal(client, subject=_subject(1.83, 80.0), model='9link')
    assert c.accepted                                # the slot is free again
    done = _result(client, c, timeout=30)
    # a goal whose solution is cached is answered from the cache, not re-solved (a cold
    # re-solve once took over 60 s in CI: solver set-up for the mesh, then k*)
    assert done.status == GoalStatus.STATUS_SUCCEEDED
    assert done.result.success and done.result.message == 'cached solution'
    assert done.result.schedule.solution_id == r.solution_id


def test_parameters_report_the_subject_and_damping_is_republished(node, client):
    n, sched = node
    r = client.call(SetSubject, f'{NODE}/set_subject',
                    SetSubject.Request(subject=_subject(1.83, 80.0)))
    assert r.success and r.cached
    got = client.call(GetParameters, f'{NODE}/get_parameters',
                      GetParameters.Request(names=['height_m', 'mass_kg']))
    assert [v.double_value for v in got.values] == [1.83, 80.0]
    refused = client.call(SetParameters, f'{NODE}/set_parameters', SetParameters.Request(
        parameters=[Parameter(name='height_m', value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=1.5))]))
    assert not refused.results[0].successful and 'set_subject' in refused.results[0].reason
    before = len(sched.msgs)
    ok = client.call(SetParameters, f'{NODE}/set_parameters', SetParameters.Request(
        parameters=[Parameter(name='damping_nm_s_per_rad', value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=0.25))]))
    assert ok.results[0].successful
    assert wait_for(lambda: len(sched.msgs) > before, timeout=10)
    assert all(sp.damping == 0.25 for sp in sched.msgs[-1].setpoints)
    bad = client.call(SetParameters, f'{NODE}/set_parameters', SetParameters.Request(
        parameters=[Parameter(name='damping_nm_s_per_rad', value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=-1.0))]))
    assert not bad.results[0].successful
    g = client.call(GetStiffness, f'{NODE}/get_stiffness', GetStiffness.Request(selector=0))
    assert g.success and g.damping == 0.25
    assert n.alive()


def test_killed_solver_fails_its_goal_restarts_and_work_completes(node, client):
    n, sched = node
    _, gh, fb = _goal(client, subject=_subject(1.72, 75.0), model='9link')
    assert gh.accepted
    assert wait_for(lambda: fb, timeout=180), n.output()
    workers = _children(n.proc.pid)
    assert workers, 'no solver process found'
    # the solver runs below the node's priority, so services keep their CPU during a solve
    node_nice = os.getpriority(os.PRIO_PROCESS, n.proc.pid)
    assert any(os.getpriority(os.PRIO_PROCESS, pid) == min(19, node_nice + 10)
               for pid in workers)
    for pid in workers:
        os.kill(pid, signal.SIGKILL)
    res = _result(client, gh, timeout=30)
    assert res.status == GoalStatus.STATUS_ABORTED
    assert 'solver process died' in res.result.message
    assert wait_for(lambda: 'restarted the solver' in n.output(), timeout=10), n.output()
    # new work is accepted and finishes in the restarted solver
    r = client.call(SetSubject, f'{NODE}/set_subject',
                    SetSubject.Request(subject=_subject(1.72, 75.0)))
    assert r.success and not r.cached
    assert wait_for(lambda: any(m.solution_id == r.solution_id for m in sched.msgs),
                    timeout=300), n.output()
    assert n.alive()


def test_use_sim_time_without_clock_keeps_the_node_working(tmp_path, client):
    name = 'toe_optimizer_sim_time'          # the module's node may still be running
    n = _start(tmp_path, 'use_sim_time:=true', name=name)
    try:
        diag = Latest(client, DiagnosticArray, '/diagnostics', 10)
        assert wait_for(lambda: len([m for m in diag.msgs if any(
            s.name == f'{name}: solver' for s in m.status)]) >= 2, timeout=60), n.output()
        g = client.call(GetStiffness, f'/{name}/get_stiffness',
                        GetStiffness.Request(selector=1, phase=0.5))
        assert g.success
        # an uncached subject, so the goal's wait loop runs: it relays feedback, passes the
        # cancel and ends the goal (before: the loop ran on a ROS-time timer that never
        # fired). Its result status with sim time stuck at 0 once came back UNKNOWN in CI
        # (rclpy's goal bookkeeping stamps with the node clock), so only the answer is checked
        _, gh, fb = _goal(client, f'/{name}', subject=_subject(1.80, 80.0), model='9link')
        assert gh.accepted
        assert wait_for(lambda: fb, timeout=180), n.output()
        cf = client.on_executor(gh.cancel_goal_async)
        assert wait_for(cf.done, timeout=10)
        res = _result(client, gh, timeout=60)
        assert not res.result.success and 'cancelled' in res.result.message
    finally:
        n.stop()
    time.sleep(0.5)
