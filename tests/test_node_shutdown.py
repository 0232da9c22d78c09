"""Ctrl-C is a clean stop for every node, also when it lands while a message is being taken.

rclpy then raises a RuntimeError from ``take_message`` for the context its SIGINT handler has
just shut down (seen as exit 1 with a traceback in 2 of 6 SIGINTs during a 4x bag replay
through ``gait_events``). Here the executor's spin does exactly that, in-process, so the
race is met every time; a RuntimeError while the context is still up must not be swallowed.
"""
import pytest
import rclpy
import rclpy.executors

from gait_analysis import analysis_node, gait_events_node
from toe_opt import optimizer_node, reference_controller_node

RACE = 'Unable to convert call argument \'0\' to Python object'


def _spin_that(shut_down_first: bool):
    def spin(*_args, **_kw):
        if shut_down_first:
            rclpy.shutdown()                     # what the SIGINT handler does
        raise RuntimeError(RACE)
    return spin


@pytest.fixture(params=['gait_events', 'analysis', 'optimizer', 'reference_controller'])
def node_main(request, monkeypatch, tmp_path):
    monkeypatch.setenv('ROS_HOME', str(tmp_path))     # default database and cache paths
    name = request.param
    # every node spins its own SingleThreadedExecutor (toe_opt.node_main.run_node)
    main = {'optimizer': optimizer_node, 'reference_controller': reference_controller_node,
            'gait_events': gait_events_node, 'analysis': analysis_node}[name].main
    return name, main, lambda spin: monkeypatch.setattr(
        rclpy.executors.SingleThreadedExecutor, 'spin', spin)


def test_runtime_error_of_a_shut_down_context_is_a_clean_exit(node_main):
    _, main, patch = node_main
    patch(_spin_that(shut_down_first=True))
    assert main([]) in (0, None)
    assert not rclpy.ok()


def test_other_runtime_errors_are_not_swallowed(node_main):
    _, main, patch = node_main
    patch(_spin_that(shut_down_first=False))
    with pytest.raises(RuntimeError, match='convert call argument'):
        main([])
    rclpy.try_shutdown()
