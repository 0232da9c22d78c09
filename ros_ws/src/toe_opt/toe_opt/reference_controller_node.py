"""``ros2 run toe_opt reference_controller``: a toe impedance controller client to start from.

It commands nothing: it logs and publishes what a device would be told, by
:class:`control.impedance_hold.ImpedanceHold`.

Subscribes: ``schedule_topic`` (toe_msgs/StiffnessSchedule, latched, default
``/toe_optimizer/stiffness_schedule``) and ``events_topic`` (toe_msgs/GaitEvent, default
``/gait_events/events``). Publishes ``~/command`` (toe_msgs/ImpedanceState: name = the
domain or ``safe_passive``, stiffness [N*m/rad], equilibrium_angle [rad], damping
[N*m*s/rad]) in the callback of the message that decides it, and logs each change as the
``opensourceleg`` calls it stands for. Parameters: ``safe_stiffness`` (N*m/rad, default 56.1
= the study's 0.98 Nm/deg spring), ``safe_damping`` (N*m*s/rad, 0.05),
``event_timeout_s`` (1.5): no event for that long, or no schedule, gives the safe setting.
"""
from __future__ import annotations

import sys
import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from toe_msgs.msg import GaitEvent, ImpedanceState, StiffnessSchedule

from .node_main import run_node
from .stamps import stamp_to_s
from .control.impedance_hold import Command, ControlError, Impedance, ImpedanceHold

SIDES = {GaitEvent.SIDE_LEFT: 'left', GaitEvent.SIDE_RIGHT: 'right'}
TYPES = {GaitEvent.HEEL_STRIKE: 'heel_strike', GaitEvent.FOOT_FLAT: 'foot_flat',
         GaitEvent.HEEL_OFF: 'heel_off', GaitEvent.TOE_OFF: 'toe_off',
         GaitEvent.TOE_STRIKE: 'toe_strike', GaitEvent.TOE_JOINT_OFF: 'toe_joint_off'}


class ReferenceController(Node):
    def __init__(self):
        super().__init__('reference_controller')
        self.declare_parameter('schedule_topic', '/toe_optimizer/stiffness_schedule')
        self.declare_parameter('events_topic', '/gait_events/events')
        self.declare_parameter('safe_stiffness', 56.1)
        self.declare_parameter('safe_damping', 0.05)
        self.declare_parameter('event_timeout_s', 1.5)
        gp = lambda n: self.get_parameter(n).value          # noqa: E731
        self.hold = ImpedanceHold(Impedance(float(gp('safe_stiffness')),
                                            float(gp('safe_damping')), 0.0),
                                  float(gp('event_timeout_s')))     # ControlError: exit 2
        self._pub = self.create_publisher(ImpedanceState, '~/command', 10)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(StiffnessSchedule, gp('schedule_topic'), self._on_schedule,
                                 latched)
        self.create_subscription(GaitEvent, gp('events_topic'), self._on_event, 100)
        self.create_timer(0.05, self._on_tick)
        self._emit(self.hold.command)

    def _on_schedule(self, msg: StiffnessSchedule) -> None:
        domains = [(sp.domain_name, Impedance(sp.stiffness, sp.damping, sp.equilibrium_angle))
                   for sp in msg.setpoints]
        if not domains:
            self._emit(self.hold.clear_schedule(f'schedule {msg.solution_id} has no domains'))
            return
        for p in self.hold.set_schedule(msg.solution_id, domains):
            self.get_logger().warning(p)
        self.get_logger().info(f'schedule {msg.solution_id}: {len(domains)} domains')
        self._emit(self.hold.command, force=True)

    def _on_event(self, msg: GaitEvent) -> None:
        side, kind = SIDES.get(msg.side), TYPES.get(msg.type)
        if side is None or kind is None:
            self.get_logger().warning(f'gait event with side {msg.side} / type {msg.type}: '
                                      'ignored', throttle_duration_sec=1.0)
            return
        stamp = stamp_to_s(msg.header.stamp)
        self._emit(self.hold.on_event(side, kind, time.monotonic(), stamp))

    def _on_tick(self) -> None:
        self._emit(self.hold.tick(time.monotonic()))

    def _emit(self, cmd: Command | None, force: bool = False) -> None:
        if cmd is None and not force:
            return
        cmd = cmd or self.hold.command
        imp = cmd.impedance
        self._pub.publish(ImpedanceState(name=cmd.domain, stiffness=imp.stiffness_nm_per_rad,
                                         equilibrium_angle=imp.equilibrium_angle_rad,
                                         damping=imp.damping_nm_s_per_rad))
        self.get_logger().info(
            f'{cmd.domain} ({cmd.reason}): set_impedance_gains(K={imp.stiffness_nm_per_rad:.3f}'
            f' N*m/rad, B={imp.damping_nm_s_per_rad:.3f} N*m*s/rad), equilibrium '
            f'{imp.equilibrium_angle_rad:.4f} rad')


def main(args=None) -> int:
    return run_node('reference_controller', ReferenceController, (ControlError, ValueError), args)


if __name__ == '__main__':
    sys.exit(main())
