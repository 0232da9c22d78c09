#!/usr/bin/env python3
"""Gait-event throughput and latency.

Offline: a synthetic lab recording of ``--minutes`` of walking (the optimal 9-link gait,
1 kHz plates x 2, 100 Hz mocap with ``--markers`` markers) is written as a bag for each
storage, then read and segmented as ``detect_events`` does; prints the seconds of each
stage and the ratio of recording time to processing time (target >= 1000x real time, i.e.
1 h in <= 3.6 s; run with ``--minutes 60`` for the full hour).
Live: starts the gait_events node; plate samples at 1 kHz, then mocap frames at 100 Hz, at
their real rates; each event received is attributed to the message that decided it and the
delay from publishing that message to receiving the event is reported (target <= 5 ms).
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time

import numpy as np
from bench_ros import node_under_test  # first: the isolated ROS domain, before rclpy loads
from gait_analysis.events.live import LEARN_S   # gait_events' learn_s (its default)



def _tiled(minutes: float, n_markers: int):
    """``minutes`` of walking: 20 steps of the optimal 9-link gait synthesized once (markers
    100 Hz, plates 1 kHz), then repeated forward in time and space (the two-step gait is
    periodic), with ``n_markers`` markers as a full lab marker set has."""
    from gait_analysis.io.lab_data import MarkerData, PlateData
    from gait_analysis.events.synthetic import synthesize
    from toe_opt.model.gait_domains import domains_for
    from toe_opt.solutions.reference import load_reference
    from toe_opt.model.walker import Walker
    sol = load_reference('9link')
    walker = Walker(sol.params)
    block = 20
    rec = synthesize(sol, walker, [d.contacts for d in domains_for('9link')], steps=block)
    period = block * sol.step_time_s
    shift = block * float(walker.com(sol.traj.q[-1][:, -1])[0] -
                          walker.com(sol.traj.q[0][:, 0])[0])
    reps = int(np.ceil(minutes * 60 / period))
    m = rec.markers
    extra = max(n_markers - len(m.names), 0)
    pos = np.concatenate([m.positions] + [m.positions[:, :1] + 0.01 * (k + 1)
                                          for k in range(extra)], axis=1)
    dx = np.array([1.0, 0.0, 0.0])
    markers = MarkerData(np.concatenate([m.t + r * period for r in range(reps)]),
                         np.arange(reps * len(m.t)), m.names + [f'extra{k}' for k in range(extra)],
                         np.concatenate([pos + r * shift * dx for r in range(reps)]))
    plates = [PlateData(p.name, np.concatenate([p.t + r * period for r in range(reps)]),
                        np.tile(p.force, (reps, 1)),
                        np.concatenate([p.cop + r * shift * dx for r in range(reps)]),
                        np.tile(p.moment, (reps, 1)), np.tile(p.free_moment, reps))
              for p in rec.plates]
    return markers, plates


def offline(minutes: float, n_markers: int, storages: list[str], repeat: int = 1,
            workers: int = 1) -> None:
    from gait_analysis.io.bag_read import read_lab_bag
    from gait_analysis.io.bag_types import typestore
    from gait_analysis.io.bag_write import write_lab_bag
    from gait_analysis.events.offline import detect_events
    from gait_analysis.events.forked import can_fork
    from toe_opt.machine import cpu_name, python_loop_ms
    m, plates = _tiled(minutes, n_markers)
    note = '' if workers < 2 or can_fork() else ' (no fork here: one)'
    print(f'offline detection: {workers} worker(s){note}; {os.cpu_count()} x {cpu_name()}',
          flush=True)
    typestore()                                  # built once per process (not per bag)
    d = tempfile.mkdtemp(prefix='toetune-bench-')
    try:
        for storage in storages:
            bag = os.path.join(d, storage)
            t0 = time.perf_counter()
            counts = write_lab_bag(bag, m, plates, storage=storage)
            t_write = time.perf_counter() - t0
            duration = float(m.t[-1] - m.t[0])
            n = sum(counts.values())
            size = sum(os.path.getsize(os.path.join(bag, f)) for f in os.listdir(bag))
            print(f'offline {storage}: {duration:.0f} s recording, {n} messages '
                  f'({len(m.names)} markers at 100 Hz, {len(plates)} plates at 1 kHz), '
                  f'{size / 1e6:.0f} MB; write {t_write:.1f} s (not counted)')
            for run in range(repeat):
                probe = python_loop_ms()
                t0 = time.perf_counter()
                lab = read_lab_bag(bag)
                t_read = time.perf_counter() - t0
                t0 = time.perf_counter()
                events, _ = detect_events(lab.markers, lab.plates, workers=workers)
                t_detect = time.perf_counter() - t0
                total = t_read + t_detect
                del lab
                print(f'  run {run + 1}: read {t_read:.2f} s ({n / t_read:,.0f} msg/s), detect '
                      f'{t_detect:.2f} s, {len(events)} events; throughput '
                      f'{duration / total:,.0f}x real time (1 h would take '
                      f'{3600 / (duration / total):.1f} s); Python loop probe '
                      f'{probe:.0f} ms', flush=True)
            shutil.rmtree(bag, ignore_errors=True)
    finally:
        shutil.rmtree(d, ignore_errors=True)


MATCH_S = 1e-3     # a received marker event is the streamed one within this [s]


def _report(what: str, delays) -> None:
    d = np.array(delays) * 1e3
    if not len(d):
        print(f'{what}: no events received')
        return
    print(f'{what}; delay from publishing the deciding message to receiving the event, ms: '
          f'p50 {np.percentile(d, 50):.2f}  p90 {np.percentile(d, 90):.2f}  '
          f'p99 {np.percentile(d, 99):.2f}  max {d.max():.2f}  (target <= 5 ms; '
          f'min {d.min():.2f}, negative would mean a wrong attribution)', flush=True)


def _live_markers(node, got, seconds: float) -> None:
    """Mocap frames of the synthetic walk at 100 Hz into the node; the frame that decides
    each marker event is known from running the same causal detector here."""
    from geometry_msgs.msg import Point
    from gait_analysis.events.live import stream_markers
    from toe_msgs.msg import MarkerFrame
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    m, _ = _tiled(seconds / 60.0, 40)               # a full lab marker set
    deciding = {(e.side, e.type, round(e.time_s, 6)): i for e, i in stream_markers(m)}
    by_kind: dict = {}
    for key in deciding:
        by_kind.setdefault(key[:2], []).append(key)
    pub = node.create_publisher(MarkerFrame, '/mocap/markers',
                                QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    t_end = time.time() + 10
    while pub.get_subscription_count() == 0 and time.time() < t_end:
        time.sleep(0.05)
    sent = np.empty(len(m.t))
    start = time.perf_counter() - m.t[0]
    for i, t in enumerate(m.t):
        msg = MarkerFrame(frame_number=int(m.frame[i]), marker_names=list(m.names),
                          positions=[Point(x=float(a), y=float(b), z=float(c))
                                     for a, b, c in m.positions[i]])
        sec = int(t)
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, int(round((t - sec) * 1e9))
        while time.perf_counter() - start < t:
            time.sleep(0.0002)
        pub.publish(msg)
        sent[i] = time.perf_counter()
    time.sleep(1.0)
    side_name = {0: 'left', 1: 'right'}
    type_name = {0: 'heel_strike', 1: 'foot_flat', 2: 'heel_off', 3: 'toe_off',
                 5: 'toe_joint_off'}
    delays, learning, received = [], [], set()
    learnt = m.t[0] + LEARN_S
    for t_rx, kind, t_ev, side, source in got:
        if source != 1 or kind not in type_name:             # markers only
            continue
        # the same event: same foot and type, within MATCH_S (the node's stamps are
        # rounded to nanoseconds, which can move a fit's sample window by one frame)
        near = [k for k in by_kind.get((side_name[side], type_name[kind]), ())
                if abs(k[2] - t_ev) <= MATCH_S and k not in received]
        if near:
            key = min(near, key=lambda k: abs(k[2] - t_ev))
            i = deciding[key]
            received.add(key)
            (learning if t_ev < learnt else delays).append(t_rx - sent[i])
    for key in sorted(set(deciding) - received, key=lambda k: k[2]):
        print(f'  not received: {key[0]} {key[1]} at {key[2]:.6f} s (decided by frame '
              f'{deciding[key]} of {len(m.t)})', flush=True)
    _report(f'live markers: {len(delays) + len(learning)} of {len(deciding)} events from '
            f'{len(m.t)} frames at 100 Hz ({len(m.names)} markers); after the learning '
            f'second, {len(delays)}', delays)
    if learning:
        # the frame that ends the learning second runs the whole second through the
        # detectors: the events inside it are published once that is done
        _report(f'live markers inside the learning second ({len(learning)}, decided by the '
                'frame that ends it)', learning)


def live(cycles: int, marker_seconds: float = 20.0) -> None:
    """Plate samples at 1 kHz (100 ms unloaded, 100 ms loaded per cycle) into the running
    node; each received event is matched to the sample that decides it (heel strike: the
    first loaded sample; toe-off: the first sample min_flight_s after the fall) and the
    delay from publishing that sample to receiving the event is reported."""
    from geometry_msgs.msg import Vector3
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from toe_msgs.msg import ForcePlate, GaitEvent
    min_flight = 0.05
    with node_under_test('gait_analysis', 'gait_events', '-p', 'plate_sides:=[plate_0=right]',
                         client='bench_gait_events') as (_proc, node):
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        got = []                           # (receive time, type, event time, side, source)
        node.create_subscription(GaitEvent, '/gait_events/events', lambda m: got.append(
            (time.perf_counter(), m.type, m.header.stamp.sec + m.header.stamp.nanosec * 1e-9,
             m.side, m.source)), qos)
        pub = node.create_publisher(ForcePlate, '/force_plates/plate_0', qos)
        t_end = time.time() + 30
        while pub.get_subscription_count() == 0 or node.count_publishers(
                '/gait_events/events') == 0:
            if time.time() > t_end:
                print('live: node not found', file=sys.stderr)
                return
            time.sleep(0.1)
        time.sleep(1.0)
        n = cycles * 200
        stamps = np.arange(1, n + 1) * 0.001
        fz = np.where(np.arange(n) % 200 >= 100, 600.0, 0.0)
        sent = np.empty(n)
        start = time.perf_counter()
        for k in range(n):
            msg = ForcePlate(plate_name='plate_0', force=Vector3(x=0.0, y=0.0, z=fz[k]))
            sec = int(stamps[k])
            msg.header.stamp.sec, msg.header.stamp.nanosec = sec, int(round(
                (stamps[k] - sec) * 1e9))
            while time.perf_counter() - start < stamps[k]:     # at the plate's real rate
                time.sleep(0.0002)
            pub.publish(msg)
            sent[k] = time.perf_counter()
        time.sleep(1.0)
        delays = []
        for t_rx, kind, t_ev, _side, _source in got:
            if kind == GaitEvent.HEEL_STRIKE:
                k = int(np.searchsorted(stamps, t_ev - 1e-9))    # first sample at/after it
            elif kind == GaitEvent.TOE_OFF:
                late = stamps - t_ev >= min_flight
                k = int(np.argmax(late)) if late.any() else -1
            else:
                continue
            if 0 <= k < n:
                delays.append(t_rx - sent[k])
        _report(f'live plates: {len(delays)} events ({2 * cycles - 1} expected) from {n} '
                'samples at 1 kHz', delays)
        got.clear()
        _live_markers(node, got, marker_seconds)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--minutes', type=float, default=2.0)
    ap.add_argument('--markers', type=int, default=40)
    ap.add_argument('--storage', choices=['sqlite3', 'mcap'], action='append',
                    help='bag storage (repeatable; default both)')
    ap.add_argument('--repeat', type=int, default=3,
                    help='read + detect each bag this many times (the first may be cold)')
    ap.add_argument('--workers', type=int, choices=(1, 2), default=None,
                    help="detection processes (default: detect_events' CLI default)")
    ap.add_argument('--live-samples', type=int, default=100,
                    help='live contact cycles of 200 ms (0: none)')
    args = ap.parse_args()
    from gait_analysis.events.forked import default_workers
    offline(args.minutes, args.markers, args.storage or ['mcap', 'sqlite3'], args.repeat,
            args.workers or default_workers())
    if args.live_samples:
        live(args.live_samples)
    return 0


if __name__ == '__main__':
    sys.exit(main())
