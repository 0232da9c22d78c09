"""The installed `toe_opt optimizer` executable (node toe_optimizer), over ROS.

One node per module (9-link, 11 points per domain, a subject other than the reference's, a
fresh cache directory): the first solve runs in the node's worker process at start-up.
"""
import math
import threading
import time

import pytest
from action_msgs.msg import GoalStatus
from rclpy.action import ActionClient
from toe_msgs.action import OptimizeStiffness
from toe_msgs.msg import GaitEvent, ImpedanceSchedule, StiffnessSchedule, StiffnessSetpoint
from toe_msgs.srv import GetStiffness, SetSubject

from ros_helpers import Latest, Launched, RosClient, wait_for

pytestmark = pytest.mark.slow
NODE = '/toe_optimizer'
START_HEIGHT = 1.78          # not the reference's subject, so the node really solves
DEG = math.pi / 180


@pytest.fixture(scope='module')
def client():
    c = RosClient('optimizer_test_client')
    yield c
    c.close()


@pytest.fixture(scope='module')
def node(tmp_path_factory, client):
    cache = tmp_path_factory.mktemp('cache')
    n = Launched('toe_opt', 'optimizer', '--ros-args', '-p', 'model:=9link',
                 '-p', f'height_m:={START_HEIGHT}', '-p', f'cache_dir:={cache}',
                 log_path=str(cache / 'optimizer.log'))
    # a subscriber that exists before the first schedule is published
    early = Latest(client, StiffnessSchedule, f'{NODE}/stiffness_schedule')
    try:
        assert wait_for(lambda: early.last is not None, timeout=300), n.output()
        yield n, cache, early
    finally:
        n.stop()


def _get(client, **kw):
    return client.call(GetStiffness, f'{NODE}/get_stiffness', GetStiffness.Request(**kw))


def test_late_subscriber_gets_the_schedule(node, client):
    n, _, early = node
    late = Latest(client, StiffnessSchedule, f'{NODE}/stiffness_schedule')
    assert wait_for(lambda: late.last is not None, timeout=10)
    s = late.last
    assert s.solution_id == early.last.solution_id and s.converged
    assert s.solver_status == 'Solve_Succeeded' and s.model == '9link'
    assert s.verified and s.verification == 'verified'
    assert [p.domain_name for p in s.setpoints] == [
        'LTO_RHO', 'RHO_LHS', 'LHS_LTS', 'LTS_RTJO', 'RTJO_RTO']
    ph = [(p.phase_start, p.phase_end) for p in s.setpoints]
    assert ph[0][0] == 0.0 and abs(ph[-1][1] - 1.0) < 1e-9
    assert all(a[1] == pytest.approx(b[0]) for a, b in zip(ph, ph[1:]))
    # the variable-stiffness schedule: k_n >= 0 everywhere, D1 marked as held flat
    assert s.toe_model == 'per-domain'
    assert all(math.isfinite(p.stiffness) and p.stiffness >= 0 and p.defined
               for p in s.setpoints)
    assert [p.held_flat for p in s.setpoints] == [True, False, False, False, False]
    assert all(math.isfinite(k) and k >= 0 for k in s.profile_stiffness)
    # push-off value is the last domain's; the spring is the one nearest to the passive k*
    assert s.push_off_stiffness == pytest.approx(s.setpoints[-1].stiffness)
    assert s.passive_verified and math.isfinite(s.passive_stiffness)
    assert s.passive_stiffness >= 0
    catalogue = {'2T': 0.56 / DEG, '3.5T': 0.98 / DEG, '5T': 1.4 / DEG}
    best = min(catalogue, key=lambda k: abs(catalogue[k] - s.passive_stiffness))
    assert s.recommended_spring.name == best
    assert s.recommended_spring.stiffness == pytest.approx(catalogue[best])
    imp = Latest(client, ImpedanceSchedule, f'{NODE}/impedance_states')
    assert wait_for(lambda: imp.last is not None, timeout=10)
    assert [st.name for st in imp.last.states] == [
        'early_stance', 'late_stance', 'early_swing', 'late_swing']
    assert imp.last.solution_id == s.solution_id


def test_node_solves_a_mesh_the_reference_does_not_answer(node):
    n, _, _ = node
    out = n.output()
    assert 'seeded the cache' not in out          # not the reference's subject: a real solve
    assert 'job 1:' in out and 'converged in' in out


def test_get_stiffness_by_domain_phase_and_event(node, client):
    _, _, early = node
    s = early.last
    for k, sp in enumerate(s.setpoints):
        r = _get(client, selector=GetStiffness.Request.BY_DOMAIN, domain_index=k)
        assert r.success and r.setpoint.domain_index == k
        assert r.solution_id == s.solution_id
        assert r.stiffness == pytest.approx(sp.stiffness) and r.stiffness >= 0
        assert sp.defined and r.message == ''
        mid = 0.5 * (sp.phase_start + sp.phase_end)
        r = _get(client, selector=GetStiffness.Request.BY_PHASE, phase=mid)
        assert r.success and r.setpoint.domain_name == sp.domain_name
    for event, name in (('heel_off', 'RHO_LHS'), ('LHS', 'LHS_LTS'), ('left_toe_off', 'LTO_RHO'),
                        ('right_toe_off', 'LTO_RHO'), ('toe_joint_off', 'RTJO_RTO'),
                        ('foot_flat', 'LTS_RTJO')):
        r = _get(client, selector=GetStiffness.Request.BY_EVENT, event=event)
        assert r.success, (event, r.message)
        assert r.setpoint.domain_name == name, event


def test_bad_requests_get_clear_errors(node, client):
    n, _, _ = node
    cases = [(dict(selector=0, domain_index=9), 'out of range'),
             (dict(selector=1, phase=1.0), 'outside [0, 1)'),
             (dict(selector=1, phase=float('nan')), 'outside'),
             (dict(selector=2, event='jump'), 'unknown event'),
             (dict(selector=7), 'unknown selector')]
    for kw, text in cases:
        r = _get(client, **kw)
        assert not r.success and text in r.message, (kw, r.message)
    bad = client.call(SetSubject, f'{NODE}/set_subject', SetSubject.Request(
        subject=_subject(3.0, 80.0)))
    assert not bad.success and 'height' in bad.message
    bad = client.call(SetSubject, f'{NODE}/set_subject', SetSubject.Request(
        subject=_subject(1.8, 80.0), model='11link'))
    assert not bad.success and 'model' in bad.message
    bad = client.call(SetSubject, f'{NODE}/set_subject', SetSubject.Request(
        subject=_subject(1.8, 80.0), toe_model='springy'))
    assert not bad.success and 'toe model' in bad.message
    for speed in (5.0, -1.0, float('nan')):
        bad = client.call(SetSubject, f'{NODE}/set_subject', SetSubject.Request(
            subject=_subject(1.8, 80.0), speed_m_s=speed))
        assert not bad.success and 'speed_m_s' in bad.message, (speed, bad.message)
    assert n.alive()


def _subject(h, m):
    from toe_msgs.msg import Subject
    return Subject(height_m=h, mass_kg=m)


def test_gait_events_drive_the_active_setpoint(node, client):
    active = Latest(client, StiffnessSetpoint, f'{NODE}/active_setpoint', 10)
    pub = client.node.create_publisher(GaitEvent, '/gait_events/events', 10)
    assert wait_for(lambda: pub.get_subscription_count() > 0, timeout=10)
    seq = [(GaitEvent.SIDE_RIGHT, GaitEvent.HEEL_OFF, 'RHO_LHS'),
           (GaitEvent.SIDE_LEFT, GaitEvent.HEEL_STRIKE, 'LHS_LTS'),
           (GaitEvent.SIDE_LEFT, GaitEvent.FOOT_FLAT, 'LTS_RTJO'),
           (GaitEvent.SIDE_RIGHT, GaitEvent.TOE_JOINT_OFF, 'RTJO_RTO'),
           (GaitEvent.SIDE_RIGHT, GaitEvent.TOE_OFF, 'LTO_RHO')]
    for side, typ, _ in seq:
        pub.publish(GaitEvent(side=side, type=typ, source=GaitEvent.SOURCE_SIMULATION))
        time.sleep(0.05)
    assert wait_for(lambda: len(active.msgs) >= len(seq), timeout=10)
    assert [m.domain_name for m in active.msgs[-len(seq):]] == [name for *_, name in seq]
    pub.publish(GaitEvent(side=1, type=42))                 # invalid type: logged, ignored
    r = _get(client, selector=0, domain_index=0)
    assert r.success


def test_set_subject_resolves_while_services_keep_answering(node, client):
    n, _, early = node
    old = early.last.solution_id
    r = client.call(SetSubject, f'{NODE}/set_subject',
                    SetSubject.Request(subject=_subject(START_HEIGHT, 84.0)))
    assert r.success and not r.cached and r.solution_id != old
    latencies, answers = [], []
    while not any(m.solution_id == r.solution_id for m in early.msgs):
        t0 = time.perf_counter()
        a = _get(client, selector=GetStiffness.Request.BY_PHASE, phase=0.5)
        latencies.append(time.perf_counter() - t0)
        answers.append(a.success)
        assert len(latencies) < 20000, n.output()
    assert all(answers) and len(latencies) > 5
    assert max(latencies) < 0.5, max(latencies)       # never blocked by the solve
    new = early.last
    assert new.subject.mass_kg == 84.0 and new.converged and new.verified
    back = client.call(SetSubject, f'{NODE}/set_subject',
                       SetSubject.Request(subject=_subject(START_HEIGHT, 80.0)))
    assert back.success and back.cached and back.solution_id == old
    assert wait_for(lambda: early.last.solution_id == old, timeout=10)


def test_optimize_action_feedback_and_cancel(node, client):
    _, _, early = node
    kept = early.last.solution_id
    ac = ActionClient(client.node, OptimizeStiffness, f'{NODE}/optimize')
    assert ac.wait_for_server(timeout_sec=10)
    feedback = []
    goal = OptimizeStiffness.Goal(subject=_subject(1.70, 80.0), model='9link',
                                  warm_start=False)
    done = threading.Event()
    fut = client.on_executor(ac.send_goal_async, goal,
                             feedback_callback=lambda fb: feedback.append(fb.feedback))
    assert wait_for(fut.done, timeout=30)            # 10 s was once too short on a loaded VM
    gh = fut.result()
    assert gh.accepted
    assert wait_for(lambda: len(feedback) >= 3, timeout=180)
    assert feedback[-1].iteration >= feedback[0].iteration
    cfut = client.on_executor(gh.cancel_goal_async)
    assert wait_for(cfut.done, timeout=10)
    rfut = client.on_executor(gh.get_result_async)
    rfut.add_done_callback(lambda _: done.set())
    assert done.wait(60)
    res = rfut.result()
    assert res.status == GoalStatus.STATUS_CANCELED
    assert not res.result.success and 'cancelled' in res.result.message
    r = _get(client, selector=0, domain_index=0)
    assert r.success and r.solution_id == kept          # last good schedule still served
    bad = client.on_executor(ac.send_goal_async,
                             OptimizeStiffness.Goal(subject=_subject(0.5, 80.0), model='9link'))
    assert wait_for(bad.done, timeout=10) and not bad.result().accepted


def test_a_goal_holds_a_walking_speed_in_a_chosen_sequence(node, client):
    """speed_m_s > 0: the speed-matched formulation, reached by a speed ramp; the schedule
    says which sequence and speed it holds. An unknown sequence is refused."""
    _, _, early = node
    original = early.last.solution_id
    assert math.isnan(early.last.speed_m_s) and early.last.sequence == 'paper'
    ac = ActionClient(client.node, OptimizeStiffness, f'{NODE}/optimize')
    assert ac.wait_for_server(timeout_sec=10)
    bad = client.on_executor(ac.send_goal_async, OptimizeStiffness.Goal(
        subject=_subject(START_HEIGHT, 80.0), model='9link', sequence='sideways'))
    assert wait_for(bad.done, timeout=10) and not bad.result().accepted
    goal = OptimizeStiffness.Goal(subject=_subject(START_HEIGHT, 80.0), model='9link',
                                  toe_model='passive', speed_m_s=0.95, sequence='paper',
                                  warm_start=True)
    fut = client.on_executor(ac.send_goal_async, goal)
    assert wait_for(fut.done, timeout=30)
    gh = fut.result()
    assert gh.accepted
    done = threading.Event()
    rfut = client.on_executor(gh.get_result_async)
    rfut.add_done_callback(lambda _: done.set())
    assert done.wait(600)
    res = rfut.result().result
    assert res.success, res.message
    s = res.schedule
    assert s.speed_m_s == pytest.approx(0.95) and s.sequence == 'paper'
    assert s.toe_model == 'passive' and s.converged
    assert [p.domain_name for p in s.setpoints] == [
        'LTO_RHO', 'RHO_LHS', 'LHS_LTS', 'LTS_RTJO', 'RTJO_RTO']
    r = _get(client, selector=0, domain_index=0)
    assert r.success and r.solution_id == s.solution_id
    assert s.solution_id != original
    # back to the node's own request (speed free): served from the cache
    back = client.call(SetSubject, f'{NODE}/set_subject', SetSubject.Request(
        subject=_subject(START_HEIGHT, 80.0)))
    assert back.success and back.cached and back.solution_id == original
    assert wait_for(lambda: early.last.solution_id == original, timeout=10)


def test_restart_loads_the_cached_solution(node, client, tmp_path):
    n, cache, early = node
    kept = early.last.solution_id
    n.stop()
    again = Launched('toe_opt', 'optimizer', '--ros-args', '-p', 'model:=9link',
                     '-p', f'height_m:={START_HEIGHT}', '-p', f'cache_dir:={cache}',
                     log_path=str(tmp_path / 'again.log'))
    try:
        sub = Latest(client, StiffnessSchedule, f'{NODE}/stiffness_schedule')
        assert wait_for(lambda: sub.last is not None and sub.last.solution_id == kept,
                        timeout=30), again.output()
        assert 'loaded cached solution' in again.output()
    finally:
        again.stop()


def test_invalid_start_parameters_exit_with_a_message(tmp_path):
    n = Launched('toe_opt', 'optimizer', '--ros-args', '-p', 'model:=11link',
                 '-p', f'cache_dir:={tmp_path}', log_path=str(tmp_path / 'bad.log'))
    assert wait_for(lambda: not n.alive(), timeout=30)
    assert n.proc.returncode == 2 and "unknown model '11link'" in n.output()


def test_a_schedule_from_an_unverified_solution_says_so(client, tmp_path):
    """5 points per domain converge but do not resolve the motion: the node still publishes
    the schedule, flagged unverified, and /diagnostics warns with the failed checks."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    diag = Latest(client, DiagnosticArray, '/diagnostics', 10)
    n = Launched('toe_opt', 'optimizer', '--ros-args', '-p', 'model:=7link',
                 '-p', 'nodes_per_domain:=5', '-p', f'cache_dir:={tmp_path}',
                 log_path=str(tmp_path / 'coarse.log'))
    try:
        sub = Latest(client, StiffnessSchedule, f'{NODE}/stiffness_schedule')
        assert wait_for(lambda: sub.last is not None, timeout=240), n.output()
        s = sub.last
        assert s.converged and not s.verified
        assert s.verification.startswith('NOT verified: ') and 'momentum' in s.verification

        def warned():
            for arr in diag.msgs[-5:]:
                for st in arr.status:
                    if st.name.startswith('toe_optimizer') and \
                            st.level == DiagnosticStatus.WARN and 'unverified' in st.message:
                        return True
            return False
        assert wait_for(warned, timeout=10), [st.message for a in diag.msgs for st in a.status]
    finally:
        n.stop()
