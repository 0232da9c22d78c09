"""``ros2 run gait_analysis replay BAG [--rate R]``: publish a bag's topics with their
recorded timing (or R times faster), for machines without ``ros2 bag play``.

Messages are published as recorded (their serialized CDR bytes), on their own topics and
types; ``--topics`` selects some. Reliable QoS with a queue of 20000 samples per topic: a
subscriber may lag that far and still get every sample. A publish the middleware refuses
(a reader's queue full) is retried until ``--stall-timeout``. Prints progress every second.
Before it exits it waits (up to ``--drain-timeout``) until every subscriber has acknowledged
every message: a lagging subscriber would otherwise lose the tail of the bag with the
replay's process. Exit 1 with one line when that wait times out.
"""
from __future__ import annotations

import argparse
import importlib
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Reader


QUEUE_DEPTH = 20000              # samples per topic a lagging subscriber may be behind


def _msg_class(msgtype: str):
    pkg, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


def _publish(pub, data: bytes, stall_timeout: float) -> bool:
    """Publish, retrying while the middleware refuses the sample (a reliable keep-all
    writer whose history is full of samples a slow subscriber has not acknowledged: Fast DDS
    blocks ``max_blocking_time`` and then fails). False when it refuses for stall_timeout s."""
    end = None
    while True:
        try:
            pub.publish(data)
            return True
        except _rclpy.RCLError:
            now = time.monotonic()
            if end is None:
                end = now + stall_timeout
                print('  a subscriber is behind: waiting for it', file=sys.stderr, flush=True)
            elif now > end:
                return False
            time.sleep(0.01)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='replay', description=__doc__.splitlines()[0])
    ap.add_argument('bag')
    ap.add_argument('--rate', type=float, default=1.0, help='speed factor (>0); 1 = real time')
    ap.add_argument('--topics', nargs='*', help='only these topics')
    ap.add_argument('--wait-subscribers', type=float, default=5.0,
                    help='wait up to this long [s] for a subscriber on every topic')
    ap.add_argument('--stall-timeout', type=float, default=60.0,
                    help='give up when a subscriber takes nothing for this long [s]')
    ap.add_argument('--drain-timeout', type=float, default=60.0,
                    help='wait up to this long [s] for the subscribers to acknowledge the '
                         'last messages')
    args = ap.parse_args(argv)
    if not args.rate > 0:
        print('replay: --rate must be > 0', file=sys.stderr)
        return 2
    if not args.stall_timeout > 0:
        print('replay: --stall-timeout must be > 0', file=sys.stderr)
        return 2
    if not args.drain_timeout >= 0:
        print('replay: --drain-timeout must be >= 0', file=sys.stderr)
        return 2
    try:
        reader = Reader(args.bag)
        reader.open()
    except Exception as exc:                              # noqa: BLE001
        print(f'replay: cannot open bag {args.bag}: {exc}', file=sys.stderr)
        return 2
    rclpy.init()
    node = rclpy.create_node('replay')
    # reliable, deep: a slow subscriber slows the replay down instead of losing samples (not
    # keep-all: Fast DDS 2.14 stalled for good once a keep-all reader had filled up)
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=QUEUE_DEPTH,
                     reliability=ReliabilityPolicy.RELIABLE)
    try:
        cons = [c for c in reader.connections if not args.topics or c.topic in args.topics]
        pubs = {}
        for c in cons:
            try:
                pubs[c.topic] = node.create_publisher(_msg_class(c.msgtype), c.topic, qos)
            except (ImportError, AttributeError, ValueError):
                print(f'replay: skipping {c.topic}: type {c.msgtype} not available',
                      file=sys.stderr)
        end = time.monotonic() + args.wait_subscribers
        while time.monotonic() < end and not all(p.get_subscription_count() for p in
                                                 pubs.values()):
            rclpy.spin_once(node, timeout_sec=0.05)
        total = sum(c.msgcount for c in cons if c.topic in pubs)
        t0_bag = t0_wall = None
        last_report = time.monotonic()
        n = 0
        for con, stamp, data in reader.messages(connections=[c for c in cons
                                                             if c.topic in pubs]):
            if t0_bag is None:
                t0_bag, t0_wall = stamp, time.monotonic()
            due = t0_wall + (stamp - t0_bag) * 1e-9 / args.rate
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            if not _publish(pubs[con.topic], bytes(data), args.stall_timeout):
                print(f'replay: {con.topic}: a subscriber took no message for '
                      f'{args.stall_timeout:g} s; stopped after {n} of {total} messages',
                      file=sys.stderr)
                return 1
            n += 1
            if time.monotonic() - last_report > 1.0:
                print(f'  {n}/{total} messages', file=sys.stderr, flush=True)
                last_report = time.monotonic()
        print(f'replayed {n} messages from {args.bag}')
        # reliable samples not yet acknowledged die with this process: wait for them
        end = time.monotonic() + args.drain_timeout
        behind = [t for t, p in pubs.items() if not p.wait_for_all_acked(
            Duration(seconds=max(0.0, end - time.monotonic())))]
        if behind:
            print(f'replay: subscribers of {", ".join(behind)} did not acknowledge the last '
                  f'messages within {args.drain_timeout:g} s; they may have missed them',
                  file=sys.stderr)
            return 1
    except KeyboardInterrupt:
        pass
    finally:
        reader.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
