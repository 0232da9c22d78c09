"""Gait-event node ``gait_events``: heel strike, foot-flat, heel-off, toe-joint-off and
toe-off from mocap + plates.

Live (parameter ``bag`` empty): subscribes to ``mocap_topic`` (toe_msgs/MarkerFrame) and
``plate_topics`` (toe_msgs/ForcePlate) and publishes toe_msgs/GaitEvent on ``~/events``
(``/gait_events/events``) in the callback of the message that decides it. The detection is
:class:`events.live_session.LiveSession` (causal detectors, the foot on a plate, new
recordings); this node adapts messages, parameters and QoS. Offline (``bag:=PATH``): the
whole bag as fast as possible (zero-phase filters), events written to ``events_json`` /
``events_csv`` / ``events_bag``, published once a subscriber is matched (waiting at most
``linger_s``), then the node exits: status 0, or 2 with one line when the bag cannot be read,
1 when an output cannot be written. Bad live input (wrong message type, NaN samples, an empty
frame, a sample out of order) is logged and the node keeps running. Detection parameters
(``threshold_n``, ``plate_sides``, marker names, ``learn_s``, ``window_s``) can be changed at
run time and restart the detectors; topics and offline outputs are read at start-up and a
change is refused.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np
import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import WriterError
from toe_msgs.msg import ForcePlate, GaitEvent as GaitEventMsg, MarkerFrame
from toe_opt.node_main import run_node
from toe_opt.stamps import stamp_to_s

from .io.bag_read import read_lab_bag
from .io.bag_types import DEFAULT_MOCAP_TOPIC, BagError
from .io.bag_write import write_events_bag
from .events.offline import DetectionConfig, detect_events, parse_plate_sides
from .gait_event import GaitEvent, events_to_csv, events_to_json
from .json_safe import write_text
from .events.live import LEARN_S
from .events.live_session import LiveSession
from .msg_convert import event_to_msg


INPUT_DEPTH = 20000    # samples queued per input topic while the node is busy (20 s of 1 kHz)
LIVE_PARAMS = ('threshold_n', 'plate_sides', 'heel_marker', 'toe_marker', 'pelvis_markers',
               'learn_s', 'window_s')


class GaitEventsNode(Node):

    def __init__(self):
        super().__init__('gait_events')
        self.declare_parameter('bag', '')
        self.declare_parameter('events_json', '')
        self.declare_parameter('events_csv', '')
        self.declare_parameter('events_bag', '')
        self.declare_parameter('mocap_topic', DEFAULT_MOCAP_TOPIC)
        self.declare_parameter('plate_topics', ['/force_plates/plate_0', '/force_plates/plate_1'])
        self.declare_parameter('plate_sides', [''])          # e.g. ['plate_0=right']
        self.declare_parameter('threshold_n', 20.0)
        # marker names: empty = recognised from the recording's marker set (io/marker_sets.py)
        self.declare_parameter('heel_marker', '')
        self.declare_parameter('toe_marker', '')
        self.declare_parameter('pelvis_markers', [''])
        self.declare_parameter('window_s', 3.0)
        self.declare_parameter('learn_s', LEARN_S)
        self.declare_parameter('linger_s', 1.0)
        gp = lambda n: self.get_parameter(n).value          # noqa: E731
        self.failed: int = 0                  # offline: exit status (2 unreadable, 1 output)
        self.cfg = self._config({n: gp(n) for n in LIVE_PARAMS})     # ValueError: exit 2
        self._pub = self.create_publisher(GaitEventMsg, '~/events',
                                          QoSProfile(depth=1000,
                                                     reliability=ReliabilityPolicy.RELIABLE))
        bag = gp('bag')
        if bag:
            self._offline(bag)
            return
        self._window = float(gp('window_s'))
        self._learn = float(gp('learn_s'))
        self._reset()
        self.add_on_set_parameters_callback(self._on_params)
        # deep reliable queues: samples wait rather than being dropped while the node is busy
        # (not keep-all: Fast DDS 2.14 stalled a keep-all reader that had filled up)
        inputs = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=INPUT_DEPTH,
                            reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(MarkerFrame, gp('mocap_topic'), self._on_frame, inputs)
        for topic in gp('plate_topics'):
            self.create_subscription(ForcePlate, topic,
                                     lambda m, _t=topic: self._on_plate(_t, m), inputs)
        self.get_logger().info(f'live: mocap {gp("mocap_topic")}, plates {gp("plate_topics")}')

    # ------------------------------------------------------------------ configuration
    @staticmethod
    def _config(p: dict) -> DetectionConfig:
        th = p['threshold_n']
        if isinstance(th, bool) or not isinstance(th, (int, float)) or \
                not math.isfinite(th) or not 0 < th < 5000:
            raise ValueError(f'threshold_n must be a force in (0, 5000) N, got {th!r}')
        for n in ('learn_s', 'window_s'):
            v = p[n]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or \
                    not math.isfinite(v) or not 0 < v <= 600:
                raise ValueError(f'{n} must be in (0, 600] s, got {v!r}')
        pelvis = tuple(str(n).strip() for n in p['pelvis_markers'] if str(n).strip())
        return DetectionConfig.for_threshold(
            float(th), heel=str(p['heel_marker']).strip() or None,
            toe=str(p['toe_marker']).strip() or None, pelvis=pelvis or None,
            plate_sides=parse_plate_sides(p['plate_sides']))

    def _reset(self) -> None:
        """Fresh detectors for every source: a new configuration."""
        self._session = LiveSession(self.cfg, self._learn, self._window, self._log)

    def _on_params(self, params) -> SetParametersResult:
        if self.get_parameter('bag').value:
            return SetParametersResult(successful=False, reason='offline mode: parameters are '
                                       'read at start-up')
        new = {n: self.get_parameter(n).value for n in LIVE_PARAMS}
        for p in params:
            if p.name not in LIVE_PARAMS:
                return SetParametersResult(successful=False,
                                           reason=f'{p.name} is read at start-up')
            new[p.name] = p.value
        try:
            cfg = self._config(new)
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.cfg, self._window, self._learn = cfg, float(new['window_s']), float(new['learn_s'])
        self._reset()
        self.get_logger().info('detection parameters changed; detectors restarted')
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ offline
    def _offline(self, bag: str) -> None:
        def progress(k, n):
            if k:
                self.get_logger().info(f'{bag}: {k}/{n} messages read')
        try:
            lab = read_lab_bag(bag, self.get_parameter('mocap_topic').value, None, progress)
        except BagError as exc:
            self.get_logger().error(str(exc))
            self.failed = 2
            return
        for w in lab.warnings:
            self.get_logger().warning(w)
        if not lab.complete:
            self.get_logger().error(f'{bag}: the bag is damaged; events from the part read')
            self.failed = 1
        events, warnings = detect_events(lab.markers, lab.plates, self.cfg)
        for w in warnings:
            self.get_logger().warning(w)
        self._offline_events = events
        out = self.get_parameter('events_json').value
        csv_out = self.get_parameter('events_csv').value
        bag_out = self.get_parameter('events_bag').value
        try:
            if out:
                write_text(out, events_to_json(events))
            if csv_out:
                write_text(csv_out, events_to_csv(events))
            if bag_out:
                write_events_bag(bag_out, events, self.get_fully_qualified_name() + '/events')
        except (OSError, ValueError, WriterError) as exc:
            self.get_logger().error(f'cannot write the events: {exc}')
            self.failed = 1
        self.get_logger().info(f'{bag}: {len(events)} events' +
                               (f' -> {out}' if out else ''))

    # ------------------------------------------------------------------ live
    def _publish(self, ev: GaitEvent) -> None:
        self._pub.publish(event_to_msg(ev))

    def _log(self, level: str, text: str) -> None:
        # one call site per severity: rclpy keys a logging call by its site
        if level == 'info':
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)

    def _on_plate(self, topic: str, msg: ForcePlate) -> None:
        name = msg.plate_name or topic.rsplit('/', 1)[-1]
        cop = (msg.center_of_pressure.x, msg.center_of_pressure.y)
        for ev in self._session.on_plate(name, stamp_to_s(msg.header.stamp),
                                         float(msg.force.z), cop):
            self._publish(ev)

    def _on_frame(self, msg: MarkerFrame) -> None:
        xyz = np.array([(p.x, p.y, p.z) for p in msg.positions], dtype=float)
        for ev in self._session.on_frame(stamp_to_s(msg.header.stamp), list(msg.marker_names),
                                         xyz):
            self._publish(ev)


def _spin(node: GaitEventsNode, executor) -> int:
    """Live: spin until shutdown. From a bag: publish once a subscriber is matched (or the
    linger time is up), then give the middleware the rest of linger_s to deliver."""
    if not node.get_parameter('bag').value:
        executor.spin()
        return node.failed
    linger = node.get_parameter('linger_s').value
    end = time.monotonic() + linger
    while rclpy.ok() and time.monotonic() < end and node._pub.get_subscription_count() == 0:
        executor.spin_once(timeout_sec=0.05)
    for e in getattr(node, '_offline_events', []):
        node._publish(e)
    end = time.monotonic() + min(linger, 1.0)
    while rclpy.ok() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    return node.failed


def main(args=None) -> int:
    return run_node('gait_events', GaitEventsNode, (ValueError, ParameterException), args,
                    spin=_spin)


if __name__ == '__main__':
    sys.exit(main())
