"""What the ROS benchmarks share: an isolated ROS domain (set on import, before rclpy starts),
the node under test started from its installed executable, and a spinning client node."""
from __future__ import annotations

import os
import random
import signal
import subprocess
import threading
from contextlib import contextmanager

os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(101, 200)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
HERE = os.path.dirname(os.path.abspath(__file__))


@contextmanager
def node_under_test(pkg: str, exe: str, *ros_args: str, client: str):
    """Start ``scripts/run PKG EXE --ros-args ...`` in its own process group and a client
    node ``client`` spun by a SingleThreadedExecutor on a thread; yields (process, node) and
    stops both (SIGINT to the node's group, SIGKILL if it has not stopped
    20 s later) on the way out."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    cmd = [os.path.join(HERE, 'run'), pkg, exe] + (['--ros-args', *ros_args] if ros_args
                                                  else [])
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    rclpy.init()
    # a lean client (no parameter services, no rosout): its executor's work per message
    # is part of every round trip measured here
    node = rclpy.create_node(client, start_parameter_services=False, enable_rosout=False)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    spin = threading.Thread(target=ex.spin, daemon=True)
    spin.start()
    try:
        yield proc, node
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            # a node that ignores SIGINT must not outlive the bench (one left busy-spinning
            # took a core for two hours): kill its whole group
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=5)
            print(f'{pkg} {exe}: did not stop on SIGINT in 20 s; killed', flush=True)
        ex.shutdown()
        spin.join(timeout=2)
        node.destroy_node()
        rclpy.try_shutdown()
