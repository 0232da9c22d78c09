"""Gait-event node ``gait_events``: heel-strike, heel-off and toe-off from mocap + plates.

Live (parameter ``bag`` empty): subscribes to ``mocap_topic`` (toe_msgs/MarkerFrame) and
``plate_topics`` (toe_msgs/ForcePlate) and publishes toe_msgs/GaitEvent on ``~/events``
(``/gait_events/events``) as soon as an event is decided: force-plate contacts from a
causal hysteresis threshold at the sample that crosses it; marker events from the last
``window_s`` of frames (filtered zero-phase over that window), published once they are
``decision_delay_s`` old, i.e. decided with that much look-ahead. Toe-offs are decided
``min_flight_s`` (50 ms) after the force falls, so that a short unloaded dip is not a step.
Offline (``bag:=PATH``): the whole bag as fast as possible (zero-phase filters), events
written to ``events_json`` / ``events_csv``, published once a subscriber is matched
(waiting at most ``linger_s``), then the node exits. Bad input (wrong message type,
NaN samples, stamps going back, a corrupt bag) is logged; the node keeps running.
"""
from __future__ import annotations

import math
import sys
import threading
import time
from collections import deque

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from toe_msgs.msg import ForcePlate, GaitEvent as GaitEventMsg, MarkerFrame

from .bag_io import DEFAULT_MOCAP_TOPIC, BagError, read_lab_bag
from .events import DetectionConfig, detect_events, marker_events
from .gait_event import GaitEvent, events_to_csv, events_to_json
from .json_safe import write_text
from .lab_data import MarkerData
from .msg_convert import event_to_msg, stamp_to_s


class PlateStream:
    """Causal contact detector of one plate: hysteresis thresholds, and unloaded dips
    shorter than ``min_flight_s`` kept inside one contact (as offline). A heel strike is
    decided at the sample that crosses the threshold; a toe-off once the plate has stayed
    unloaded for ``min_flight_s`` (its time is still the interpolated crossing)."""

    def __init__(self, name: str, on_n: float, off_n: float, min_flight_s: float):
        self.name, self.on_n, self.off_n, self.min_flight = name, on_n, off_n, min_flight_s
        self.loaded = None
        self.last = None                   # (t, fz)
        self.pending_off = None            # crossing time of a fall not yet decided
        self.cop = (math.nan, math.nan)
        self.period = None                 # smallest sample interval seen [s]

    def push(self, t: float, fz: float, cop_xy) -> list[tuple[str, float]]:
        out = []
        if not math.isfinite(fz):
            return out
        if self.last is not None and t <= self.last[0]:
            raise ValueError(f'{self.name}: stamp {t:.6f} s not after {self.last[0]:.6f} s')
        if self.last is not None:
            dt = t - self.last[0]
            self.period = dt if self.period is None else min(self.period, dt)
        if fz > self.on_n and all(math.isfinite(c) for c in cop_xy):
            self.cop = cop_xy
        if self.loaded is None:
            self.loaded = fz > self.on_n
        elif not self.loaded and fz > self.on_n:
            self.loaded = True
            if self.pending_off is not None:          # a dip, not a flight
                self.pending_off = None
            else:
                out.append(('heel_strike', self._cross(t, fz, self.on_n)))
        elif self.loaded and fz < self.off_n:
            self.loaded = False
            self.pending_off = self._cross(t, fz, self.off_n)
        if self.pending_off is not None and not self.loaded and \
                t - self.pending_off >= self.min_flight:
            out.append(('toe_off', self.pending_off))
            self.pending_off = None
        self.last = (t, fz)
        return out

    def _cross(self, t, fz, level) -> float:
        t0, f0 = self.last
        return t0 + (level - f0) / (fz - f0) * (t - t0) if fz != f0 else t


class GaitEventsNode(Node):

    def __init__(self):
        super().__init__('gait_events')
        self.declare_parameter('bag', '')
        self.declare_parameter('events_json', '')
        self.declare_parameter('events_csv', '')
        self.declare_parameter('mocap_topic', DEFAULT_MOCAP_TOPIC)
        self.declare_parameter('plate_topics', ['/force_plates/plate_0', '/force_plates/plate_1'])
        self.declare_parameter('plate_sides', [''])          # e.g. ['plate_0=right']
        self.declare_parameter('threshold_n', 20.0)
        self.declare_parameter('heel_marker', 'Heel')
        self.declare_parameter('toe_marker', 'Toe.Tip')
        self.declare_parameter('pelvis_markers', ['V.Sacral'])
        self.declare_parameter('window_s', 3.0)
        self.declare_parameter('decision_delay_s', 0.3)
        self.declare_parameter('linger_s', 1.0)
        gp = lambda n: self.get_parameter(n).value          # noqa: E731
        sides = dict(s.split('=', 1) for s in gp('plate_sides') if '=' in s)
        self.cfg = DetectionConfig.for_threshold(
            float(gp('threshold_n')), heel=gp('heel_marker'), toe=gp('toe_marker'),
            pelvis=tuple(gp('pelvis_markers')), plate_sides=sides)
        self._pub = self.create_publisher(GaitEventMsg, '~/events',
                                          QoSProfile(depth=1000,
                                                     reliability=ReliabilityPolicy.RELIABLE))
        self.published: list[GaitEvent] = []
        self._lock = threading.Lock()
        bag = gp('bag')
        if bag:
            self._offline(bag)
            return
        self._plates: dict[str, PlateStream] = {}
        self._pending_plate: list = []
        self._frames: deque = deque()
        self._names: list[str] | None = None
        self._last_frame_t = -math.inf
        self._window = float(gp('window_s'))
        self._delay = float(gp('decision_delay_s'))
        # keep-all: samples queue up rather than being dropped while the node is busy
        inputs = QoSProfile(history=HistoryPolicy.KEEP_ALL,
                            reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(MarkerFrame, gp('mocap_topic'), self._on_frame, inputs)
        for topic in gp('plate_topics'):
            self.create_subscription(ForcePlate, topic,
                                     lambda m, _t=topic: self._on_plate(_t, m), inputs)
        self.create_timer(0.05, self._decide_markers)
        self.get_logger().info(f'live: mocap {gp("mocap_topic")}, plates {gp("plate_topics")}')

    # ------------------------------------------------------------------ offline
    def _offline(self, bag: str) -> None:
        def progress(k, n):
            if k:
                self.get_logger().info(f'{bag}: {k}/{n} messages read')
        try:
            lab = read_lab_bag(bag, self.get_parameter('mocap_topic').value, None, progress)
        except BagError as exc:
            self.get_logger().error(str(exc))
            return
        for w in lab.warnings:
            self.get_logger().warning(w)
        events, warnings = detect_events(lab.markers, lab.plates, self.cfg)
        for w in warnings:
            self.get_logger().warning(w)
        self._offline_events = events
        out = self.get_parameter('events_json').value
        if out:
            write_text(out, events_to_json(events))
        csv_out = self.get_parameter('events_csv').value
        if csv_out:
            write_text(csv_out, events_to_csv(events))
        self.get_logger().info(f'{bag}: {len(events)} events' +
                               (f' -> {out}' if out else ''))

    # ------------------------------------------------------------------ live
    def _publish(self, ev: GaitEvent) -> None:
        with self._lock:
            self.published.append(ev)
        self._pub.publish(event_to_msg(ev))

    def _on_plate(self, topic: str, msg: ForcePlate) -> None:
        name = msg.plate_name or topic.rsplit('/', 1)[-1]
        ps = self._plates.setdefault(name, PlateStream(name, self.cfg.contact_on_n,
                                                       self.cfg.contact_off_n,
                                                       self.cfg.min_flight_s))
        t = stamp_to_s(msg.header.stamp)
        if ps.last is not None and ps.period and t - ps.last[0] > 5 * ps.period:
            self.get_logger().warning(f'{name}: {1e3 * (t - ps.last[0]):.1f} ms without samples '
                                      f'before {t:.3f} s (dropped?)', throttle_duration_sec=1.0)
        try:
            crossed = ps.push(t, float(msg.force.z),
                              (msg.center_of_pressure.x, msg.center_of_pressure.y))
        except ValueError as exc:
            self.get_logger().warning(f'{exc}; sample ignored', throttle_duration_sec=1.0)
            return
        for kind, tc in crossed:
            side = self.cfg.plate_sides.get(name)
            if side is not None:
                self._publish(GaitEvent(tc, side, kind, 'force_plate', 1.0, name))
            else:                   # the foot on the plate: decided by the markers at tc
                self._pending_plate.append((kind, tc, name, ps.cop))
        self._assign_pending()

    def _assign_pending(self) -> None:
        """Plate events waiting for a marker frame at their time to tell the foot."""
        keep = []
        for kind, tc, name, cop in self._pending_plate:
            if not self._frames or self._frames[-1][0] < tc:
                if self._plates[name].last[0] - tc > 1.0:       # a second on, still no frame
                    self.get_logger().warning(f'{name}: no marker frames at {tc:.3f} s; event '
                                              'not assigned to a foot (set plate_sides)')
                    continue
                keep.append((kind, tc, name, cop))
                continue
            side = self._side_near(cop, tc)
            if side is None:
                self.get_logger().warning(f'{name}: contact event at {tc:.3f} s not assigned '
                                          'to a foot (no markers; set plate_sides)')
                continue
            self._publish(GaitEvent(tc, side, kind, 'force_plate', 1.0, name))
        self._pending_plate = keep

    def _side_near(self, cop_xy, t: float) -> str | None:
        """Foot whose heel-toe midpoint is nearest the CoP in the frame nearest time t."""
        if not self._frames or not all(math.isfinite(c) for c in cop_xy):
            return None
        _, pos = min(self._frames, key=lambda f: abs(f[0] - t))
        best, dist = None, math.inf
        for side, p in (('left', 'L.'), ('right', 'R.')):
            try:
                i = self._names.index(p + self.cfg.heel)
                j = self._names.index(p + self.cfg.toe)
            except ValueError:
                continue
            mid = 0.5 * (pos[i, :2] + pos[j, :2])
            d = float(np.hypot(mid[0] - cop_xy[0], mid[1] - cop_xy[1]))
            if d < dist:
                best, dist = side, d
        return best

    def _on_frame(self, msg: MarkerFrame) -> None:
        t = stamp_to_s(msg.header.stamp)
        if len(msg.positions) != len(msg.marker_names):
            self.get_logger().warning('marker frame with names/positions of different length; '
                                      'ignored', throttle_duration_sec=1.0)
            return
        if t <= self._last_frame_t:
            self.get_logger().warning(f'mocap stamp {t:.6f} s not after the previous frame; '
                                      'ignored', throttle_duration_sec=1.0)
            return
        names = list(msg.marker_names)
        if self._names is None:
            self._names = names
        pos = np.full((len(self._names), 3), np.nan)
        idx = {n: k for k, n in enumerate(names)}
        for j, n in enumerate(self._names):
            if n in idx:
                p = msg.positions[idx[n]]
                pos[j] = (p.x, p.y, p.z)
        self._last_frame_t = t
        self._frames.append((t, pos))
        while self._frames and self._frames[0][0] < t - self._window:
            self._frames.popleft()
        if self._pending_plate:
            self._assign_pending()

    def _decide_markers(self) -> None:
        """Marker events from the recent window, published once decision_delay_s old."""
        if len(self._frames) < 20:
            return
        t = np.array([f[0] for f in self._frames])
        pos = np.stack([f[1] for f in self._frames])
        m = MarkerData(t, np.arange(len(t)), self._names, pos)
        found = marker_events(m, self.cfg, [])
        horizon = t[-1] - self._delay
        with self._lock:
            done = [e for e in self.published if e.source == 'markers']
        for e in sorted(found):
            if e.time_s > horizon:
                continue
            if any(d.side == e.side and d.type == e.type and abs(d.time_s - e.time_s) < 0.2
                   for d in done):
                continue
            self._publish(e)
            done.append(e)


def main(args=None) -> int:
    rclpy.init(args=args)
    node = GaitEventsNode()
    try:
        if not node.get_parameter('bag').value:
            rclpy.spin(node)
        else:
            # publish once a subscriber is matched (or the linger time is up), then give the
            # middleware the rest of linger_s to deliver
            linger = node.get_parameter('linger_s').value
            end = time.monotonic() + linger
            while rclpy.ok() and time.monotonic() < end and \
                    node._pub.get_subscription_count() == 0:
                rclpy.spin_once(node, timeout_sec=0.05)
            for e in getattr(node, '_offline_events', []):
                node._publish(e)
            end = time.monotonic() + min(linger, 1.0)
            while rclpy.ok() and time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
