"""The entry point every ToeTune node shares: start, spin, stop cleanly.

A node whose constructor rejects its parameters exits 2 with one line on stderr (no
traceback); Ctrl-C or an external shutdown ends the spin with exit 0.
"""
from __future__ import annotations

import sys
from typing import Callable

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

Spin = Callable[[Node, Executor], 'int | None']


def _spin_forever(node: Node, executor: Executor) -> None:
    executor.spin()


def run_node(name: str, make: Callable[[], Node], errors: tuple, args=None,
             spin: Spin = _spin_forever) -> int:
    """Build the node with ``make`` and run it with ``spin(node, executor)`` (default: spin
    until shutdown), whose return value (None: 0) is the exit status; ``errors``: the
    exception types of bad start-up input (reported as ``<name>: error: ...``, exit 2)."""
    rclpy.init(args=args)
    try:
        node = make()
    except errors as exc:
        print(f'{name}: error: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    status = 0
    try:
        status = spin(node, executor) or 0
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
    return status
