"""Gait-event node ``gait_events``: heel-strike, heel-off and toe-off from mocap + plates.

Live (parameter ``bag`` empty): subscribes to ``mocap_topic`` (toe_msgs/MarkerFrame) and
``plate_topics`` (toe_msgs/ForcePlate) and publishes toe_msgs/GaitEvent on ``~/events``
(``/gait_events/events``) in the callback of the message that decides it (causal
detectors of :mod:`live_events`): force-plate contacts at the sample that crosses the
threshold (toe-offs ``min_flight_s`` = 50 ms after the force falls, so that a short unloaded
dip is not a step); marker events from causally filtered heel and toe heights, at the frame
that shows them (the first ``learn_s`` of frames teach the contact heights). Marker frames of
the last ``window_s`` are kept to tell which foot is on a plate.
Offline (``bag:=PATH``): the whole bag as fast as possible (zero-phase filters), events
written to ``events_json`` / ``events_csv`` / ``events_bag``, published once a subscriber is matched
(waiting at most ``linger_s``), then the node exits: status 0, or 2 with one line when
the bag cannot be read, 1 when an output cannot be written. Bad live input (wrong message
type, NaN samples, an empty frame, a sample out of order) is logged and the node keeps
running; a mocap or plate stamp more than ``NEW_RECORDING_S`` before the previous one is a
new recording (a replayed or looped bag, a restarted mocap system): that source's detectors
start afresh and say so once. Each source restarts on its own, because a node that lags
serves its subscriptions out of time order (the plates may be in the new recording while the
markers finish the old one); a plate event waits for the marker frames of its own recording
to tell the foot. Detection parameters (``threshold_n``,
``plate_sides``, marker names, ``learn_s``, ``window_s``) can be changed at run time and
restart the detectors; topics and offline outputs are read at start-up and a change is refused.
"""
from __future__ import annotations

import math
import sys
import time
from collections import deque

import numpy as np
import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import WriterError
from toe_msgs.msg import ForcePlate, GaitEvent as GaitEventMsg, MarkerFrame

from .io.bag_io import DEFAULT_MOCAP_TOPIC, BagError, read_lab_bag, write_events_bag
from .events.offline import DetectionConfig, detect_events, parse_plate_sides
from .io.marker_sets import MarkerSetError, recognise
from .gait_event import GaitEvent, events_to_csv, events_to_json
from .json_safe import write_text
from .events.live import FootStream, PlateStream
from .msg_convert import event_to_msg, stamp_to_s


NEW_RECORDING_S = 1.0  # a stamp this far back starts a new recording (less: out of order)
MAX_PLATES = 16        # distinct plate names kept (a stream of new names is not unbounded state)
MAX_PENDING = 256      # plate events waiting for marker frames to tell the foot
INPUT_DEPTH = 20000    # samples queued per input topic while the node is busy (20 s of 1 kHz)
MAX_STREAM_LAG_S = 60.0  # marker frames kept while a plate stream lags this far behind them
SIDES = ('left', 'right')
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
        self.declare_parameter('learn_s', 1.0)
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
        self._plates: dict[str, PlateStream] = {}
        self._plate_recording: dict[str, int] = {}
        self._pending_plate: list = []
        self._ignored_plates: set[str] = set()
        self._mocap_recording = 0
        self._reset_markers()

    def _reset_markers(self) -> None:
        """Fresh marker detectors (the plates keep theirs)."""
        self._frames: deque = deque()
        self._names: list[str] | None = None
        self._last_frame_t = -math.inf
        self._last_frame_wall = -math.inf       # monotonic time the last frame came [s]
        self._evicted_to = -math.inf            # stamp of the newest frame dropped [s]
        self._feet = {side: FootStream(side, self.cfg, self._learn) for side in SIDES}
        self._foot_idx: dict[str, tuple[int, int]] | None = None

    def _new_plate(self, name: str) -> PlateStream:
        return PlateStream(name, self.cfg.contact_on_n, self.cfg.contact_off_n,
                           self.cfg.min_flight_s)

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

    def _on_plate(self, topic: str, msg: ForcePlate) -> None:
        name = msg.plate_name or topic.rsplit('/', 1)[-1]
        if name not in self._plates and len(self._plates) >= MAX_PLATES:
            if name not in self._ignored_plates and len(self._ignored_plates) < MAX_PLATES:
                self._ignored_plates.add(name)
                self.get_logger().warning(f'more than {MAX_PLATES} plate names; samples of '
                                          f'{name!r} (and later new names) ignored')
            return
        ps = self._plates.get(name)
        if ps is None:
            ps = self._plates[name] = self._new_plate(name)
            self._plate_recording.setdefault(name, 0)
        t = stamp_to_s(msg.header.stamp)
        if ps.last is not None and t < ps.last[0] - NEW_RECORDING_S:
            # this source only: when the node lags, the other streams may still be in the
            # recording before (they are served out of time order)
            self.get_logger().warning(f'{name}: stamp {t:.3f} s before the previous sample '
                                      f'({ps.last[0]:.3f} s): a new recording, plate '
                                      'detector restarted')
            ps = self._plates[name] = self._new_plate(name)
            self._plate_recording[name] += 1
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
                if len(self._pending_plate) >= MAX_PENDING:
                    dropped = self._pending_plate.pop(0)
                    self.get_logger().warning(f'{dropped[2]}: contact event at '
                                              f'{dropped[1]:.3f} s not assigned to a foot '
                                              '(no marker frames came; set plate_sides)',
                                              throttle_duration_sec=1.0)
                self._pending_plate.append((kind, tc, name, ps.cop,
                                            self._plate_recording[name]))
        self._assign_pending()

    def _assign_pending(self) -> None:
        """Plate events waiting for a marker frame at their time to tell the foot."""
        keep = []
        for kind, tc, name, cop, rec in self._pending_plate:
            if rec < self._mocap_recording:       # the markers have moved on to a newer one
                self.get_logger().warning(f'{name}: contact event at {tc:.3f} s not assigned '
                                          'to a foot (the markers restarted first)')
                continue
            if rec > self._mocap_recording:       # the markers are still in the one before
                keep.append((kind, tc, name, cop, rec))
                continue
            if not self._frames or self._frames[-1][0] < tc:
                # wait while the markers still come (a lagging node serves its streams out
                # of step); give up once they have been silent for window_s
                if self._plate_recording[name] == rec and \
                        self._plates[name].last[0] - tc > self._window and \
                        time.monotonic() - self._last_frame_wall > self._window:
                    self.get_logger().warning(f'{name}: no marker frames at {tc:.3f} s; event '
                                              'not assigned to a foot (set plate_sides)')
                    continue
                keep.append((kind, tc, name, cop, rec))
                continue
            if tc <= self._evicted_to:
                self.get_logger().warning(f'{name}: the marker frames at {tc:.3f} s are gone '
                                          f'(plates more than {MAX_STREAM_LAG_S:g} s behind); '
                                          'event not assigned to a foot (set plate_sides)')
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
        for side in ('left', 'right'):
            fs = self._feet[side]
            try:
                i = self._names.index(fs.heel_name)
                j = self._names.index(fs.toe_name)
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
        if not msg.marker_names:
            self.get_logger().warning('empty marker frame; ignored', throttle_duration_sec=1.0)
            return
        if self._last_frame_t - NEW_RECORDING_S <= t <= self._last_frame_t:
            self.get_logger().warning(f'mocap stamp {t:.6f} s not after the previous frame; '
                                      'ignored', throttle_duration_sec=1.0)
            return
        if t < self._last_frame_t:
            self.get_logger().warning(f'mocap stamp {t:.3f} s before the previous frame '
                                      f'({self._last_frame_t:.3f} s): a new recording, '
                                      'marker detectors restarted')
            self._reset_markers()
            self._mocap_recording += 1
        names = list(msg.marker_names)
        if self._names is None:
            self._names = names
            self._choose_markers()
        pos = np.full((len(self._names), 3), np.nan)
        idx = {n: k for k, n in enumerate(names)}
        for j, n in enumerate(self._names):
            if n in idx:
                p = msg.positions[idx[n]]
                pos[j] = (p.x, p.y, p.z)
        self._last_frame_t = t
        self._last_frame_wall = time.monotonic()
        self._frames.append((t, pos))
        self._evict_frames(t)
        if self._pending_plate:
            self._assign_pending()
        self._marker_events(t, pos)

    def _evict_frames(self, t: float) -> None:
        """Drop frames older than window_s before the slowest stream that may still ask for
        them: the plates of this recording lag the markers when the node is behind (its
        streams are taken in turn, the 100 Hz markers catch up before the 1 kHz plates)."""
        horizon = t
        for name, ps in self._plates.items():
            if ps.last is not None and self._plate_recording[name] == self._mocap_recording:
                horizon = min(horizon, ps.last[0])
        horizon = max(horizon, t - MAX_STREAM_LAG_S) - self._window
        while self._frames and self._frames[0][0] < horizon:
            self._evicted_to = self._frames.popleft()[0]

    def _choose_markers(self) -> None:
        """Heel and toe markers of each foot from the first frame's names (recognised unless
        named by the parameters); said once in the log."""
        if not self._names or all(fs.heel_name and fs.toe_name for fs in self._feet.values()):
            return
        try:
            choice = recognise(self._names, self.cfg.heel, self.cfg.toe, self.cfg.pelvis)
        except MarkerSetError as exc:
            self.get_logger().warning(f'no marker events: {exc}')
            return
        for side, fs in self._feet.items():
            fs.heel_name, fs.toe_name = choice.heel[side], choice.toe[side]
            fs.mtp_name = choice.mtp.get(side)
        self.get_logger().info(choice.describe())
        if choice.missing_mtp():
            self.get_logger().warning(choice.missing_mtp())

    def _marker_events(self, t: float, pos: np.ndarray) -> None:
        """Push the frame's heel, toe and MTP heights through each foot's causal detector
        and publish what it decides."""
        if self._foot_idx is None:
            self._foot_idx = {}
            self._choose_markers()
            for side, fs in self._feet.items():
                if fs.heel_name in self._names and fs.toe_name in self._names:
                    self._foot_idx[side] = (self._names.index(fs.heel_name),
                                            self._names.index(fs.toe_name),
                                            self._names.index(fs.mtp_name)
                                            if fs.mtp_name in self._names else None)
                else:
                    self.get_logger().warning(f'{side}: no {fs.heel_name} / {fs.toe_name} '
                                              'markers; no marker events for that foot')
        for side, (i, j, k) in self._foot_idx.items():
            mtp = float(pos[k, 2]) if k is not None else math.nan
            for ev in self._feet[side].push(t, float(pos[i, 2]), float(pos[j, 2]), mtp):
                self._publish(ev)

def main(args=None) -> int:
    rclpy.init(args=args)
    try:
        node = GaitEventsNode()
    except (ValueError, ParameterException) as exc:
        print(f'gait_events: error: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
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
    except RuntimeError:
        # Ctrl-C while a message is being taken: rclpy reports the context it has just shut
        # down as a RuntimeError from take_message (as in ros/joint_state_publisher#117).
        # That is a clean stop; any other RuntimeError is not
        if rclpy.ok():
            raise
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return node.failed


if __name__ == '__main__':
    sys.exit(main())
