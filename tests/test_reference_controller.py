"""The reference impedance controller: its ROS-free core, and the installed executable."""
import math
import time

import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from toe_msgs.msg import GaitEvent, ImpedanceState, StiffnessSchedule, StiffnessSetpoint

from ros_helpers import Launched, RosClient, wait_for
from toe_opt.control.impedance_hold import ControlError, Impedance, ImpedanceHold

SAFE = Impedance(56.1, 0.05, 0.0)
DOMAINS = ['LTO_RHO', 'RHO_LHS', 'LHS_LTS', 'LTS_RTJO', 'RTJO_RTO']


def _schedule(bad=None):
    return [(name, Impedance(float('nan') if name == bad else 10.0 * (i + 1), 0.1, 0.01 * i))
            for i, name in enumerate(DOMAINS)]


def test_events_walk_the_domains_for_either_foot():
    h = ImpedanceHold(SAFE)
    assert h.command.domain == 'safe_passive'
    assert h.on_event('right', 'heel_off', 0.0) is None                   # no schedule yet
    assert h.command.domain == 'safe_passive' and h.command.impedance == SAFE
    assert h.set_schedule('s1', _schedule()) == []
    walk = [('left', 'toe_off'), ('right', 'heel_off'), ('left', 'heel_strike'),
            ('left', 'foot_flat'), ('right', 'toe_joint_off')]
    got = [h.on_event(s, k, 0.1 * i).domain for i, (s, k) in enumerate(walk)]
    assert got == DOMAINS
    # the mirrored step: the other foot's events open the same domains
    mirrored = [({'left': 'right', 'right': 'left'}[s], k) for s, k in walk]
    got = [h.on_event(s, k, 1 + 0.1 * i).domain for i, (s, k) in enumerate(mirrored)]
    assert got == DOMAINS
    assert h.command.impedance == Impedance(50.0, 0.1, 0.04)
    # a new schedule: the domain held takes its values; one it lacks gives the safe setting
    # until an event opens one of its domains; other events keep the command
    h.set_schedule('s1b', [(n, Impedance(1.0, 0.2, 0.0)) for n in DOMAINS])
    assert h.command.domain == 'RTJO_RTO' and h.command.impedance == Impedance(1.0, 0.2, 0.0)
    h.set_schedule('s1c', _schedule()[:2])
    assert h.command.domain == 'safe_passive' and 'waiting' in h.command.reason
    assert h.on_event('left', 'heel_strike', 2.0) is None
    assert h.on_event('right', 'heel_off', 2.1).domain == 'RHO_LHS'


def test_unusable_values_are_never_commanded():
    h = ImpedanceHold(SAFE)
    problems = h.set_schedule('s2', _schedule(bad='RHO_LHS') +
                              [('XYZ', Impedance(1, 1, 0))])
    assert any('RHO_LHS' in p and 'not a finite number' in p for p in problems)
    assert any("'XYZ'" in p for p in problems)
    cmd = h.on_event('right', 'heel_off', 0.0)
    assert cmd.domain == 'safe_passive' and cmd.impedance == SAFE and 'RHO_LHS' in cmd.reason
    h.set_schedule('s3', [(n, Impedance(-1.0 if n == 'LHS_LTS' else 5.0, 0.1, 0.0))
                          for n in DOMAINS])
    assert h.on_event('left', 'heel_strike', 0.1).impedance == SAFE
    for bad in (Impedance(1.0, 0.1, 2.0), Impedance(1.0, float('inf'), 0.0),
                Impedance(None, 0.1, 0.0)):
        assert bad.problem()
    with pytest.raises(ControlError):
        ImpedanceHold(Impedance(-1.0, 0.0, 0.0))


def test_silence_falls_back_to_the_safe_setting():
    h = ImpedanceHold(SAFE, event_timeout_s=1.0)
    h.set_schedule('s', _schedule())
    assert h.on_event('left', 'toe_off', 10.0).domain == 'LTO_RHO'
    assert h.tick(10.5) is None
    cmd = h.tick(11.2)
    assert cmd.domain == 'safe_passive' and 'no gait event for 1 s' in cmd.reason
    assert h.on_event('right', 'heel_off', 11.3).domain == 'RHO_LHS'
    assert h.clear_schedule('schedule gone').impedance == SAFE


LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.mark.slow
def test_node_follows_the_schedule_and_the_events(tmp_path):
    c = RosClient('controller_test')
    cmds = []
    c.node.create_subscription(ImpedanceState, '/reference_controller/command',
                               lambda m: cmds.append((time.monotonic(), m)), 100)
    pub_s = c.node.create_publisher(StiffnessSchedule, '/toe_optimizer/stiffness_schedule',
                                    LATCHED)
    pub_e = c.node.create_publisher(GaitEvent, '/gait_events/events', 100)
    n = Launched('toe_opt', 'reference_controller', '--ros-args', '-p',
                 'event_timeout_s:=1.0', log_path=str(tmp_path / 'rc.log'))
    try:
        sched = StiffnessSchedule(solution_id='abc')
        for i, name in enumerate(DOMAINS):
            k = float('nan') if name == 'LHS_LTS' else 10.0 * (i + 1)
            sched.setpoints.append(StiffnessSetpoint(domain_index=i, domain_name=name,
                                                     stiffness=k, damping=0.1,
                                                     equilibrium_angle=0.0, defined=True))
        pub_s.publish(sched)
        assert wait_for(lambda: 'schedule abc: 5 domains' in n.output(), timeout=30), \
            n.output()
        assert 'LHS_LTS' in n.output() and 'not a finite number' in n.output()
        assert wait_for(lambda: pub_e.get_subscription_count() > 0, timeout=10)
        walk = [(0, 3), (1, 2), (0, 0), (0, 1), (1, 5)]       # LTO RHO LHS LTS RTJO
        want = ['LTO_RHO', 'RHO_LHS', 'safe_passive', 'LTS_RTJO', 'RTJO_RTO']  # LHS_LTS: NaN
        # the schedule's own command can still be on its way when the walk starts (its log
        # line is written first), so each event waits for its own domain, not for any message
        lat = []
        for _ in range(3):
            for (side, kind), name in zip(walk, want):
                before = len(cmds)
                t0 = time.monotonic()
                pub_e.publish(GaitEvent(side=side, type=kind, source=1))
                mine = lambda: [t for t, m in cmds[before:] if m.name == name]   # noqa: E731
                assert wait_for(mine, timeout=5, period=0.0005), \
                    (name, [m.name for _, m in cmds])
                lat.append(mine()[0] - t0)
        names = [m.name for _, m in cmds]
        assert names[-5:] == want, names
        assert all(math.isfinite(m.stiffness) and m.stiffness >= 0 for _, m in cmds)
        # silence: the safe setting within the timeout (+ the 50 ms tick)
        assert wait_for(lambda: cmds[-1][1].name == 'safe_passive', timeout=3)
        assert 'no gait event for 1 s' in n.output()
        assert n.alive()
        # event -> command, through two processes (not a benchmark: a sanity bound)
        assert np.median(lat) < 0.05, lat
    finally:
        n.stop()
        c.close()


def test_a_late_event_does_not_move_the_domain_back():
    # detectors decide some events later than others (a foot-flat after its plateau window,
    # a lagging plate): one stamped before the event that opened the current domain changes
    # nothing; one far older is a restarted clock (a replay begun again)
    from toe_opt.event_codes import EventClock, domain_walk
    c = EventClock(window_s=2.0)
    assert c.fresh(1.0) and not c.fresh(0.5) and c.fresh(1.0) and c.fresh(1.2)
    assert c.fresh(-5.0) and c.latest == -5.0
    walk = domain_walk(DOMAINS, [(1.40, 'right', 'toe_off'), (1.45, 'left', 'heel_off'),
                                 (0.62, 'right', 'heel_strike'), (1.41, 'left', 'toe_off'),
                                 (1.60, 'right', 'heel_strike')])
    assert walk == [(1.40, 'LTO_RHO'), (1.45, 'RHO_LHS'), (1.60, 'LHS_LTS')]
    hold = ImpedanceHold(SAFE, 1.5)
    hold.set_schedule('s', _schedule())
    assert hold.on_event('right', 'toe_off', 0.0, stamp=1.40).domain == 'LTO_RHO'
    assert hold.on_event('left', 'heel_off', 0.0, stamp=1.45).domain == 'RHO_LHS'
    assert hold.on_event('right', 'heel_strike', 0.0, stamp=0.62) is None
    assert hold.command.domain == 'RHO_LHS'
    assert hold.on_event('right', 'heel_strike', 0.0, stamp=1.60).domain == 'LHS_LTS'
    # without a stamp the order of arrival decides, as before
    assert hold.on_event('left', 'toe_off', 0.0).domain == 'LTO_RHO'
