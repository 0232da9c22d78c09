#!/usr/bin/env python3
"""Load test of the optimizer node's ~/get_stiffness: throughput and latency percentiles,
idle and while a re-optimisation runs in the node's worker.

Starts its own node (``scripts/run toe_opt optimizer``, fresh cache, 9-link, 5 points per
domain unless told otherwise) on an isolated ROS domain, waits for the first schedule, then:

1. idle: ``--calls`` sequential calls (one in flight) -> latency p50/p90/p99/max, calls/s;
2. idle, pipelined: ``--window`` requests kept in flight -> sustained calls/s;
3. during a solve: ``set_subject`` (mass +5 %) then the same measurements until it ends.

Target (issue #4): >= 500 calls/s sustained, p99 <= 5 ms.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import threading
import time

import numpy as np
from bench_ros import node_under_test  # first: the isolated ROS domain, before rclpy loads
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from toe_msgs.msg import StiffnessSchedule, Subject
from toe_msgs.srv import GetStiffness, SetSubject

SRV = '/toe_optimizer/get_stiffness'


def sequential(node, cli, n):
    lat = []
    req = GetStiffness.Request(selector=GetStiffness.Request.BY_PHASE, phase=0.5)
    t0 = time.perf_counter()
    for _ in range(n):
        t = time.perf_counter()
        done = threading.Event()
        fut = cli.call_async(req)
        fut.add_done_callback(lambda _f: done.set())
        done.wait(5.0)
        if not fut.done() or not fut.result().success:
            raise RuntimeError('get_stiffness failed')
        lat.append(time.perf_counter() - t)
    return np.array(lat), n / (time.perf_counter() - t0)


def pipelined(cli, n, window):
    req = GetStiffness.Request(selector=GetStiffness.Request.BY_DOMAIN, domain_index=0)
    sem = threading.Semaphore(window)
    finished = threading.Event()
    count = [0]
    lock = threading.Lock()

    def on_done(_f):
        sem.release()
        with lock:
            count[0] += 1
            if count[0] == n:
                finished.set()

    t0 = time.perf_counter()
    for _ in range(n):
        sem.acquire()
        cli.call_async(req).add_done_callback(on_done)
    finished.wait(60)
    return count[0] / (time.perf_counter() - t0)


def report(label, lat, rate, piped):
    ms = lat * 1e3
    print(f'{label:<14} sequential {rate:7.0f} calls/s   latency ms p50 {np.percentile(ms, 50):.2f}'
          f'  p90 {np.percentile(ms, 90):.2f}  p99 {np.percentile(ms, 99):.2f}'
          f'  max {ms.max():.2f}   pipelined {piped:7.0f} calls/s', flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--calls', type=int, default=3000)
    ap.add_argument('--window', type=int, default=8)
    ap.add_argument('--model', default='9link')
    ap.add_argument('--nodes-per-domain', type=int, default=5)
    args = ap.parse_args()
    cache = tempfile.mkdtemp(prefix='toetune-bench-')
    with node_under_test('toe_opt', 'optimizer', '-p', f'model:={args.model}', '-p',
                         f'nodes_per_domain:={args.nodes_per_domain}',
                         '-p', f'cache_dir:={cache}', client='bench_services') as (proc, node):
        schedules = []
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(StiffnessSchedule, '/toe_optimizer/stiffness_schedule',
                                 schedules.append, qos)
        t0 = time.perf_counter()
        while not schedules:
            if time.perf_counter() - t0 > 300 or proc.poll() is not None:
                print('node did not publish a schedule', file=sys.stderr)
                return 1
            time.sleep(0.1)
        print(f'first schedule after {time.perf_counter() - t0:.1f} s '
              f'({args.model}, {args.nodes_per_domain} points per domain)', flush=True)
        cli = node.create_client(GetStiffness, SRV)
        cli.wait_for_service(timeout_sec=10)
        sequential(node, cli, 200)                                  # warm up discovery
        lat, rate = sequential(node, cli, args.calls)
        report('idle', lat, rate, pipelined(cli, args.calls, args.window))
        sc = node.create_client(SetSubject, '/toe_optimizer/set_subject')
        sc.wait_for_service(timeout_sec=10)
        done = threading.Event()
        fut = sc.call_async(SetSubject.Request(subject=Subject(height_m=1.83, mass_kg=84.0)))
        fut.add_done_callback(lambda _f: done.set())
        done.wait(10)
        target = fut.result().solution_id
        n0 = len(schedules)
        lat_all, rates, piped = [], [], []
        while len(schedules) == n0 or schedules[-1].solution_id != target:
            lat, rate = sequential(node, cli, 500)
            lat_all.append(lat)
            rates.append(rate)
            piped.append(pipelined(cli, 500, args.window))
            if len(lat_all) > 400:
                break
        report('during solve', np.concatenate(lat_all), float(np.mean(rates)),
               float(np.mean(piped)))
        print(f'  ({len(lat_all) * 1000} calls while the worker solved)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
