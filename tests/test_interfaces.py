"""toe_msgs: generated types import and travel over DDS (pub/sub, service, action types)."""
import math
import threading
import time

import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.executors import MultiThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from toe_msgs.action import OptimizeStiffness  # noqa: E402
from toe_msgs.msg import (ForcePlate, GaitEvent, MarkerFrame, StiffnessSchedule,  # noqa: E402
                          StiffnessSetpoint)
from toe_msgs.srv import GetStiffness, RecordPreference, SetSubject  # noqa: E402


@pytest.fixture
def ros():
    context = rclpy.context.Context()
    rclpy.init(context=context)
    executor = MultiThreadedExecutor(context=context)
    thread = threading.Thread(target=executor.spin, daemon=True)
    nodes = []

    def make(name):
        node = rclpy.create_node(name, context=context)
        nodes.append(node)
        executor.add_node(node)
        return node

    thread.start()
    yield make
    executor.shutdown()
    for n in nodes:
        n.destroy_node()
    rclpy.shutdown(context=context)


def _wait(pred, timeout=10.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.02)
    return False


def test_types_have_documented_fields_and_constants():
    sp = StiffnessSetpoint(domain_index=4, domain_name='RTJO_RTO', phase_start=0.8,
                           phase_end=1.0, stiffness=59.6, equilibrium_angle=0.0, damping=0.1)
    assert sp.domain_name == 'RTJO_RTO' and sp.stiffness == pytest.approx(59.6)
    sched = StiffnessSchedule(model='9link', setpoints=[sp])
    sched.subject.height_m, sched.subject.mass_kg = 1.83, 80.0
    sched.profile_phase = [0.0, 0.5]
    sched.profile_stiffness = [float('nan'), 10.0]
    assert math.isnan(sched.profile_stiffness[0])
    assert {GaitEvent.HEEL_STRIKE, GaitEvent.HEEL_OFF, GaitEvent.TOE_OFF,
            GaitEvent.FOOT_FLAT, GaitEvent.TOE_STRIKE} == {0, 2, 3, 1, 4}
    assert GaitEvent.SIDE_LEFT != GaitEvent.SIDE_RIGHT
    assert GetStiffness.Request.BY_PHASE == 1
    frame = MarkerFrame(frame_number=7, marker_names=['LHEE'])
    assert frame.frame_number == 7
    assert hasattr(ForcePlate(), 'center_of_pressure')
    goal = OptimizeStiffness.Goal(model='7link')
    assert goal.model == '7link'
    assert hasattr(OptimizeStiffness.Feedback(), 'infeasibility')
    assert hasattr(SetSubject.Response(), 'solution_id')
    assert RecordPreference.Request(score=5, update=True).update is True


def test_latched_schedule_reaches_late_subscriber(ros):
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub_node = ros('schedule_pub')
    pub = pub_node.create_publisher(StiffnessSchedule, 'schedule', qos)
    msg = StiffnessSchedule(model='9link', push_off_stiffness=59.6)
    msg.setpoints = [StiffnessSetpoint(domain_index=i, domain_name=f'D{i}', stiffness=float(i))
                     for i in range(5)]
    pub.publish(msg)
    time.sleep(0.2)
    got = []
    sub_node = ros('schedule_sub')
    sub_node.create_subscription(StiffnessSchedule, 'schedule', got.append, qos)
    assert _wait(lambda: got), 'late subscriber never received the transient-local schedule'
    assert got[0].model == '9link'
    assert [s.domain_name for s in got[0].setpoints] == ['D0', 'D1', 'D2', 'D3', 'D4']
    assert got[0].push_off_stiffness == pytest.approx(59.6)


def test_gait_event_pub_sub(ros):
    got = []
    sub_node = ros('event_sub')
    sub_node.create_subscription(GaitEvent, 'events', got.append, 10)
    pub_node = ros('event_pub')
    pub = pub_node.create_publisher(GaitEvent, 'events', 10)
    assert _wait(lambda: pub.get_subscription_count() > 0)
    ev = GaitEvent(side=GaitEvent.SIDE_RIGHT, type=GaitEvent.HEEL_OFF,
                   source=GaitEvent.SOURCE_MARKERS, confidence=0.9)
    ev.header.stamp.sec, ev.header.stamp.nanosec = 12, 500_000_000
    pub.publish(ev)
    assert _wait(lambda: got)
    assert (got[0].side, got[0].type, got[0].header.stamp.nanosec) == (1, 2, 500_000_000)


def test_service_round_trip(ros):
    server = ros('stiffness_server')

    def handle(req, resp):
        if req.selector == GetStiffness.Request.BY_PHASE and 0.0 <= req.phase < 1.0:
            resp.success = True
            resp.stiffness = 100.0 * req.phase
        else:
            resp.success = False
            resp.message = 'phase outside [0, 1)'
        return resp

    server.create_service(GetStiffness, 'get_stiffness', handle)
    client_node = ros('stiffness_client')
    cli = client_node.create_client(GetStiffness, 'get_stiffness')
    assert cli.wait_for_service(timeout_sec=10.0)
    ok = cli.call(GetStiffness.Request(selector=GetStiffness.Request.BY_PHASE, phase=0.25),
                  timeout_sec=10.0)
    assert ok.success and ok.stiffness == pytest.approx(25.0)
    bad = cli.call(GetStiffness.Request(selector=GetStiffness.Request.BY_PHASE, phase=1.5),
                   timeout_sec=10.0)
    assert not bad.success and 'phase' in bad.message
