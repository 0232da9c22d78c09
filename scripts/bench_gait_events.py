#!/usr/bin/env python3
"""Gait-event throughput and latency.

Offline: a synthetic lab bag of ``--minutes`` of walking (1 kHz plates x 2, 100 Hz mocap
with ``--markers`` markers; the optimal 9-link gait repeated) is written, then read and
segmented as ``detect_events`` does; prints the seconds for each stage and the ratio of
recording time to processing time (target: >= 1000x real time, i.e. 1 h in <= 3.6 s).
Live: starts the gait_events node, publishes plate samples and reports the delay from
publishing the sample that decides a contact event to receiving that event (target <= 5 ms;
a toe-off is decided 50 ms after the force falls, so that a short dip is not a step).
"""
from __future__ import annotations

import argparse
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(101, 200)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
HERE = os.path.dirname(os.path.abspath(__file__))


def offline(minutes: float, n_markers: int) -> None:
    from gait_analysis.bag_io import read_lab_bag, write_lab_bag
    from gait_analysis.events import detect_events
    from gait_analysis.lab_data import MarkerData
    from gait_analysis.synthetic import synthesize
    from toe_opt.gait_domains import domains_for
    from toe_opt.reference import load_reference
    from toe_opt.walker import Walker
    sol = load_reference('9link')
    steps = int(np.ceil(minutes * 60 / sol.step_time_s))
    rec = synthesize(sol, Walker(sol.params), [d.contacts for d in domains_for('9link')],
                     steps=steps)
    m = rec.markers
    extra = n_markers - len(m.names)
    if extra > 0:                               # more markers, as a full lab marker set has
        pos = np.concatenate([m.positions] + [m.positions[:, :1] + 0.01 * (k + 1)
                                              for k in range(extra)], axis=1)
        m = MarkerData(m.t, m.frame, m.names + [f'extra{k}' for k in range(extra)], pos)
    d = tempfile.mkdtemp(prefix='toetune-bench-')
    try:
        bag = os.path.join(d, 'walk')
        t0 = time.perf_counter()
        counts = write_lab_bag(bag, m, rec.plates)
        t_write = time.perf_counter() - t0
        duration = float(m.t[-1] - m.t[0])
        n = sum(counts.values())
        t0 = time.perf_counter()
        lab = read_lab_bag(bag)
        t_read = time.perf_counter() - t0
        t0 = time.perf_counter()
        events, _ = detect_events(lab.markers, lab.plates)
        t_detect = time.perf_counter() - t0
        total = t_read + t_detect
        print(f'offline: {duration:.0f} s recording, {n} messages ({len(m.names)} markers, '
              f'2 plates at 1 kHz); write {t_write:.1f} s (not counted)')
        print(f'  read {t_read:.2f} s ({n / t_read:,.0f} msg/s), detect {t_detect:.2f} s, '
              f'{len(events)} events')
        print(f'  throughput {duration / total:,.0f}x real time '
              f'(1 h would take {3600 / (duration / total):.1f} s)', flush=True)
    finally:
        shutil.rmtree(d, ignore_errors=True)


def live(samples: int) -> None:
    import rclpy
    from geometry_msgs.msg import Vector3
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from toe_msgs.msg import ForcePlate, GaitEvent
    proc = subprocess.Popen([os.path.join(HERE, 'run'), 'gait_analysis', 'gait_events',
                             '--ros-args', '-p', 'plate_sides:=[plate_0=right]'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    rclpy.init()
    node = rclpy.create_node('bench_gait_events')
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    spin = threading.Thread(target=ex.spin, daemon=True)
    spin.start()
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    got = []
    node.create_subscription(GaitEvent, '/gait_events/events',
                             lambda m: got.append(time.perf_counter()), qos)
    pub = node.create_publisher(ForcePlate, '/force_plates/plate_0', qos)
    try:
        t_end = time.time() + 30
        while pub.get_subscription_count() == 0 or node.count_publishers(
                '/gait_events/events') == 0:
            if time.time() > t_end:
                print('live: node not found', file=sys.stderr)
                return
            time.sleep(0.1)
        time.sleep(1.0)
        delays = []
        t = 0.0
        start = time.perf_counter()
        for k in range(samples):
            # 100 ms unloaded, 100 ms loaded (1 kHz): the first loaded sample decides a heel
            # strike; a toe-off is decided by the sample min_flight_s (50 ms) after the fall
            for j in range(200):
                t += 0.001
                fz = 600.0 if j >= 100 else 0.0
                msg = ForcePlate(plate_name='plate_0', force=Vector3(x=0.0, y=0.0, z=fz))
                msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int((t % 1) * 1e9)
                while time.perf_counter() - start < t:      # at the plate's real rate
                    time.sleep(0.0002)
                n0 = len(got)
                sent = time.perf_counter()
                pub.publish(msg)
                if k > 0 and j in (51, 100):
                    while len(got) == n0 and time.perf_counter() - sent < 0.5:
                        time.sleep(0.0001)
                    if len(got) > n0:
                        delays.append(got[-1] - sent)
                    start += time.perf_counter() - sent              # do not count the wait
        d = np.array(delays) * 1e3
        print(f'live: {len(d)} events, publish-to-event delay ms p50 {np.percentile(d, 50):.2f}'
              f'  p90 {np.percentile(d, 90):.2f}  p99 {np.percentile(d, 99):.2f}  '
              f'max {d.max():.2f}')
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=20)
        ex.shutdown()
        spin.join(timeout=2)
        node.destroy_node()
        rclpy.try_shutdown()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--minutes', type=float, default=2.0)
    ap.add_argument('--markers', type=int, default=40)
    ap.add_argument('--live-samples', type=int, default=100, help='contact cycles')
    args = ap.parse_args()
    offline(args.minutes, args.markers)
    live(args.live_samples)
    return 0


if __name__ == '__main__':
    sys.exit(main())
