#!/usr/bin/env python3
"""Latency of the reference controller: a gait event published -> its command received.

Starts ``toe_opt reference_controller`` on an isolated ROS domain, gives it a five-domain
schedule, then publishes ``--events`` gait events at ``--rate`` Hz cycling through the
domain-opening events, each one changing the command, and times each event to the
``~/command`` it causes (publisher and subscriber in this process, the node in its own).
Prints p50 / p90 / p99 / max [ms] and the CPU. Target (issue #22): p99 <= 5 ms.
"""
from __future__ import annotations

import argparse
import sys
import threading
import time

import numpy as np
from bench_ros import node_under_test  # first: the isolated ROS domain, before rclpy loads
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from toe_msgs.msg import GaitEvent, ImpedanceState, StiffnessSchedule, StiffnessSetpoint
from toe_opt.event_codes import EVENT_TYPE_CODES, opening_events
from toe_opt.machine import cpu_name
from toe_opt.model.gait_domains import domains_for, sequences_for


def opening_event(domain_name: str) -> tuple[int, int]:
    """(GaitEvent side, type) of the first event that opens ``domain_name``."""
    code = opening_events(domain_name)[0]                        # e.g. 'LTO'
    kind = min(k for k, v in EVENT_TYPE_CODES.items() if v == code[1:])
    return (0 if code[0] == 'L' else 1), kind


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--events', type=int, default=2000)
    ap.add_argument('--rate', type=float, default=100.0)
    ap.add_argument('--sequence', default='paper', choices=sequences_for('9link'),
                    help="the schedule's contact sequence (its domains, in order)")
    args = ap.parse_args(argv)
    domains = [d.name for d in domains_for('9link', args.sequence)]
    walk = [opening_event(n) for n in domains]          # the events opening them, in order
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    with node_under_test('toe_opt', 'reference_controller', '-p', 'event_timeout_s:=5.0',
                         client='controller_bench') as (_proc, node):
        got = threading.Event()
        box = {}

        def on_cmd(msg):
            box['t'] = time.perf_counter()
            box['name'] = msg.name
            got.set()
        node.create_subscription(ImpedanceState, '/reference_controller/command', on_cmd, 100)
        ps = node.create_publisher(StiffnessSchedule, '/toe_optimizer/stiffness_schedule',
                                   latched)
        pe = node.create_publisher(GaitEvent, '/gait_events/events', 100)
        sched = StiffnessSchedule(solution_id='bench')
        sched.setpoints = [StiffnessSetpoint(domain_index=i, domain_name=n,
                                             stiffness=10.0 * (i + 1), damping=0.1)
                           for i, n in enumerate(domains)]
        end = time.monotonic() + 30
        while pe.get_subscription_count() == 0 and time.monotonic() < end:
            time.sleep(0.05)
        ps.publish(sched)
        time.sleep(1.0)
        lat, missed = [], 0
        period = 1.0 / args.rate
        for i in range(args.events):
            side, kind = walk[i % len(walk)]
            got.clear()
            t0 = time.perf_counter()
            pe.publish(GaitEvent(side=side, type=kind, source=GaitEvent.SOURCE_MARKERS))
            if got.wait(1.0) and box.get('name') == domains[i % len(domains)]:
                lat.append(box['t'] - t0)
            else:
                missed += 1
            time.sleep(max(0.0, period - (time.perf_counter() - t0)))
            if (i + 1) % 500 == 0:
                print(f'  {i + 1}/{args.events} events', file=sys.stderr, flush=True)
    if not lat:
        print('no command came back', file=sys.stderr)
        return 1
    ms = 1e3 * np.asarray(lat)
    print(f'reference_controller event -> command, {len(lat)} events at {args.rate:g} Hz '
          f'({missed} without the expected command); {cpu_name()}:')
    print(f'  p50 {np.percentile(ms, 50):.2f} ms  p90 {np.percentile(ms, 90):.2f} ms  '
          f'p99 {np.percentile(ms, 99):.2f} ms  max {ms.max():.2f} ms')
    return 0


if __name__ == '__main__':
    sys.exit(main())
