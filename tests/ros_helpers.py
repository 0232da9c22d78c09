"""Helpers for tests that launch installed executables and talk to them over ROS."""
from __future__ import annotations

import os
import signal
import subprocess
import threading
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# the QoS of the nodes' latched topics (schedules, impedance states)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Launched:
    """An executable started through ``scripts/run PKG EXE`` (exec'd: same PID)."""

    def __init__(self, pkg: str, exe: str, *args: str, log_path: str | None = None):
        self.log_path = log_path or os.path.join('/tmp', f'toetune-{pkg}-{exe}-{os.getpid()}.log')
        self._log = open(self.log_path, 'wb')
        self.proc = subprocess.Popen([os.path.join(REPO_ROOT, 'scripts', 'run'), pkg, exe, *args],
                                     stdout=self._log, stderr=subprocess.STDOUT,
                                     start_new_session=True)

    def output(self) -> str:
        self._log.flush()
        with open(self.log_path, 'rb') as f:
            return f.read().decode(errors='replace')

    def alive(self) -> bool:
        return self.proc.poll() is None

    def kill(self, sig=signal.SIGKILL) -> None:
        if self.alive():
            os.killpg(self.proc.pid, sig)
        self.proc.wait(timeout=20)

    def stop(self) -> None:
        if self.alive():
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.kill()
        self._log.close()


class RosClient:
    """A test-side node spun in a background thread."""

    def __init__(self, name: str):
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()

    def on_executor(self, fn, *args, timeout: float = 30.0, **kwargs):
        """``fn(*args, **kwargs)`` run on the executor's thread; its return value.

        For action clients: rclpy's ActionClient records a request only after sending it, so
        a reply the executor thread handles in between is dropped as "unexpected" and the
        future never completes (ros2/rclpy#1123, no lock in the pinned rclpy 7.1). A request
        sent from the executor's own thread cannot interleave with its replies."""
        done, box = threading.Event(), {}

        def run():
            try:
                box['value'] = fn(*args, **kwargs)
            except BaseException as exc:           # noqa: BLE001 - re-raised in the caller
                box['error'] = exc
            finally:
                done.set()
        self.executor.create_task(run)
        if not done.wait(timeout):
            raise TimeoutError(f'{getattr(fn, "__name__", fn)} did not run within {timeout} s')
        if 'error' in box:
            raise box['error']
        return box['value']

    def call(self, srv_type, name: str, request, timeout: float = 30.0,
             attempt_timeout: float = 3.0):
        """Call a service, retrying while no answer comes (e.g. a server that was just
        restarted is still announced by its dead predecessor). Raises on overall timeout."""
        end = time.monotonic() + timeout
        cli = self.node.create_client(srv_type, name)
        try:
            while time.monotonic() < end:
                if not cli.wait_for_service(timeout_sec=min(1.0, max(0.01, end - time.monotonic()))):
                    continue
                resp = cli.call(request, timeout_sec=attempt_timeout)
                if resp is not None:
                    return resp
            raise TimeoutError(f'service {name}: no answer within {timeout} s')
        finally:
            self.node.destroy_client(cli)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def wait_for(pred, timeout: float = 20.0, period: float = 0.05) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(period)
    return False


class Latest:
    """Subscriber (on a RosClient's node) keeping every message of a topic."""

    def __init__(self, client, msg_type, topic, qos=LATCHED):
        self.msgs = []
        client.node.create_subscription(msg_type, topic, self.msgs.append, qos)

    @property
    def last(self):
        return self.msgs[-1] if self.msgs else None
