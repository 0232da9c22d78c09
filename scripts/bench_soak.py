#!/usr/bin/env python3
"""Soak benchmark: a long session through the live nodes, faster than real time.

1. analysis node: one hour (``--hours``) of gait events (both feet, heel strike / heel-off /
   toe-off, force-plate and marker reports with their latencies) published at ``--speed`` x
   real time; every ``--prefs-every`` s of session a ``record_preference`` call and a
   ``get_stiffness`` call to the optimizer node. Reports published strides against expected
   (every stride must arrive), the p50 / p99 latency of both services, and the memory growth
   of each node (VmRSS after a warm-up and at the end).
2. gait_events node: a synthetic recording replayed ``--loops`` times (``replay --rate``):
   each replay is a new recording, the same events must come each time; memory growth.

Prints its figures; exit 0 when every stride arrived and both p99 are <= 10 ms.
Run with the workspace sourced: ``scripts/bench_soak.py [--hours 1 --speed 10]``.
"""
from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

HERE = os.path.dirname(os.path.abspath(__file__))
RUN = os.path.join(HERE, 'run')
RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)


def rss_mb(pid: int) -> float:
    with open(f'/proc/{pid}/status') as f:
        for ln in f:
            if ln.startswith('VmRSS:'):
                return int(ln.split()[1]) / 1024.0
    return float('nan')


def start(pkg, exe, *args, log):
    return subprocess.Popen([RUN, pkg, exe, *args], stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def events(hours: float, seed: int = 0):
    """(time, side, type, source) of a walk: stride ~1.1 s; plates report 80 % of the strikes
    and toe-offs, markers all events a few ms off."""
    rng = random.Random(seed)
    out, t = [], 1.0
    codes = {'heel_strike': 0, 'heel_off': 2, 'toe_off': 3}
    while t < hours * 3600.0:
        T = 1.1 + 0.03 * rng.gauss(0, 1)
        for side, ph in ((1, 0.0), (0, 0.5)):
            for typ, f in (('heel_strike', 0.0), ('heel_off', 0.3), ('toe_off', 0.62)):
                te = t + (ph + f) * T
                out.append((te + 0.006 * rng.gauss(0, 1), side, codes[typ], 2))   # markers
                if typ != 'heel_off' and rng.random() < 0.8:
                    out.append((te, side, codes[typ], 0))                         # plate
        t += T
    out.sort()
    n_cycles = {s: sum(1 for e in out if e[1] == s and e[2] == 0 and e[3] == 2)
                for s in (0, 1)}
    return out, sum(n - 1 for n in n_cycles.values())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--hours', type=float, default=1.0)
    ap.add_argument('--speed', type=float, default=10.0)
    ap.add_argument('--prefs-every', type=float, default=30.0, help='session seconds')
    ap.add_argument('--loops', type=int, default=3)
    args = ap.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(101, 200)))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    from toe_msgs.msg import GaitEvent, StrideTiming
    from toe_msgs.srv import GetStiffness, RecordPreference

    tmp = tempfile.mkdtemp(prefix='toetune-soak-')
    log = open(os.path.join(tmp, 'nodes.log'), 'wb')
    analysis = start('gait_analysis', 'analysis', '--ros-args', '-p',
                     f'db_path:={tmp}/prefs.sqlite', '-p', 'subject:=soak', log=log)
    optimizer = start('toe_opt', 'optimizer', '--ros-args', '-p', f'cache_dir:={tmp}/cache',
                      log=log)
    gait = start('gait_analysis', 'gait_events', log=log)
    rclpy.init()
    node = rclpy.create_node('soak_client')
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    spin = threading.Thread(target=ex.spin, daemon=True)
    spin.start()
    strides, gait_events = [], []
    node.create_subscription(StrideTiming, '/gait_analysis/stride_timing', strides.append,
                             RELIABLE)
    node.create_subscription(GaitEvent, '/gait_events/events', gait_events.append, RELIABLE)
    pub = node.create_publisher(GaitEvent, '/gait_events/events', RELIABLE)
    rec = node.create_client(RecordPreference, '/gait_analysis/record_preference')
    get = node.create_client(GetStiffness, '/toe_optimizer/get_stiffness')
    try:
        for c in (rec, get):
            assert c.wait_for_service(timeout_sec=60), 'service did not appear'
        end = time.monotonic() + 30
        while pub.get_subscription_count() < 2 and time.monotonic() < end:
            time.sleep(0.1)
        evs, expected = events(args.hours)
        print(f'session: {args.hours:g} h, {len(evs)} events, {expected} strides expected, '
              f'at {args.speed:g}x real time', flush=True)
        lat = {'record_preference': [], 'get_stiffness': []}

        def timed(client, req, key):
            t0 = time.perf_counter()
            fut = client.call_async(req)
            while not fut.done():
                time.sleep(0.0005)
            lat[key].append(1e3 * (time.perf_counter() - t0))
            return fut.result()

        conds = ['0', '0.56', '0.98', '1.4', 'inf']
        t_wall0, t_sess0 = time.perf_counter(), evs[0][0]
        next_pref, k_pref, warm_rss = t_sess0 + args.prefs_every, 0, None
        for i, (t, side, typ, src) in enumerate(evs):
            due = t_wall0 + (t - t_sess0) / args.speed
            while time.perf_counter() < due:
                time.sleep(min(0.002, max(0.0, due - time.perf_counter())))
            m = GaitEvent(side=side, type=typ, source=src)
            m.header.stamp.sec, m.header.stamp.nanosec = int(t), int((t % 1) * 1e9)
            pub.publish(m)
            if t >= next_pref:
                next_pref += args.prefs_every
                k_pref += 1
                timed(rec, RecordPreference.Request(subject=f'S{k_pref}',
                                                    condition=conds[k_pref % 5], score=3),
                      'record_preference')
                timed(get, GetStiffness.Request(selector=1, phase=0.5), 'get_stiffness')
            if warm_rss is None and t - t_sess0 > 120:
                warm_rss = {n: rss_mb(p.pid) for n, p in (('analysis', analysis),
                                                           ('optimizer', optimizer))}
            if i % 5000 == 0:
                print(f'  {i}/{len(evs)} events, {len(strides)} strides', flush=True)
        wall = time.perf_counter() - t_wall0
        end = time.monotonic() + 10
        while len(strides) < expected and time.monotonic() < end:
            time.sleep(0.1)
        end_rss = {n: rss_mb(p.pid) for n, p in (('analysis', analysis), ('optimizer', optimizer))}
        print(f'\nanalysis: {len(strides)} strides published of {expected} expected; '
              f'{len(evs)} events in {wall:.0f} s ({len(evs) / wall:.0f} events/s, '
              f'{(evs[-1][0] - t_sess0) / wall:.1f}x real time)')
        ok = len(strides) == expected
        for key, v in lat.items():
            a = np.array(v)
            p99 = float(np.percentile(a, 99))
            ok &= p99 <= 10.0
            print(f'{key}: {len(a)} calls, p50 {np.percentile(a, 50):.2f} ms, p99 {p99:.2f} ms, '
                  f'max {a.max():.2f} ms')
        for n in end_rss:
            print(f'{n} memory: {warm_rss[n]:.1f} MB after warm-up -> {end_rss[n]:.1f} MB at the '
                  f'end ({end_rss[n] - warm_rss[n]:+.1f} MB)')
        # gait_events: the same recording replayed, each time a new recording
        bag = os.path.join(tmp, 'walk')
        subprocess.run([RUN, 'gait_analysis', 'synth_bag', '--steps', '20', '--out', bag],
                       check=True, capture_output=True)
        counts, rss = [], [rss_mb(gait.pid)]
        for _ in range(args.loops):
            before = len(gait_events)
            t0 = time.perf_counter()
            subprocess.run([RUN, 'gait_analysis', 'replay', bag, '--rate', '4'], check=True,
                           capture_output=True)
            # the node may still work through its queue: wait until no event came for 3 s
            last, still = len(gait_events), 0
            while still < 6:
                time.sleep(0.5)
                still = still + 1 if len(gait_events) == last else 0
                last = len(gait_events)
            counts.append(len(gait_events) - before)
            rss.append(rss_mb(gait.pid))
            print(f'gait_events replay: {counts[-1]} events in {time.perf_counter() - t0:.1f} s, '
                  f'memory {rss[-1]:.1f} MB', flush=True)
        same = len(set(counts)) == 1 and counts[0] > 0
        ok &= same
        print(f'gait_events: events per replay {counts} ({"the same" if same else "DIFFER"}); '
              f'memory {rss[0]:.1f} -> {rss[-1]:.1f} MB')
        return 0 if ok else 1
    finally:
        for p in (analysis, optimizer, gait):
            try:
                os.killpg(p.pid, 2)
                p.wait(timeout=10)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                os.killpg(p.pid, 9)
        ex.shutdown()
        spin.join(timeout=5)
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
