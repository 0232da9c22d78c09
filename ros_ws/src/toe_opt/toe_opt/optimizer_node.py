"""Optimizer node ``toe_optimizer``: toe stiffness setpoints for prosthesis controllers.

On start it loads the cached solution for its parameters (subject height/mass, model,
collocation options) or solves in a worker process, then publishes:

- ``~/stiffness_schedule`` (toe_msgs/StiffnessSchedule; reliable, transient local) and
  ``~/impedance_states`` (toe_msgs/ImpedanceSchedule: the four-state impedance mapping);
- ``~/active_setpoint`` (toe_msgs/StiffnessSetpoint) whenever a gait event arrives on
  ``events_topic`` (toe_msgs/GaitEvent): the setpoint of the domain the walker is in now (an
  event stamped before the last one that moved it arrived late and is ignored:
  :class:`event_codes.EventClock`);
- ``/diagnostics`` (diagnostic_msgs/DiagnosticArray, 1 Hz): solver state.

Services ``~/get_stiffness`` (by domain, phase or event) and ``~/set_subject`` (answers at
once, re-optimises warm-started in the worker, publishes when done); action ``~/optimize``
(feedback per IPOPT iteration, cancellable). All stiffness values are N m/rad.

Toe model (parameter ``toe_model``, a ``set_subject`` / goal option): ``per-domain`` (default;
one optimised k_n >= 0 per domain, for a variable-stiffness device), ``passive`` (one spring)
or ``actuated`` (the paper's free toe torque). For the 9-link walker every job also solves the
free-k passive spring; its k* chooses the recommended spring. The 7-link walker has no toe
joint and always uses ``actuated`` (its setpoints are 0, marked undefined).

Gait formulation (parameters ``speed_m_s`` and ``sequence``, also per goal and per
``set_subject`` call): ``speed_m_s`` 0 (default) is the paper's (effort per step, step time
<= 0.7 s); > 0 holds that mean walking speed with the effort per metre, step time and length
free (reached by a speed ramp from the seed's own speed). ``sequence`` picks the contact
sequence (``gait_domains.SEQUENCES``: ``paper``, ``coincident``, ...); the schedule says
which one and which speed it holds, and its setpoints and ``get_stiffness`` follow that
domain order.
"""
from __future__ import annotations

import itertools
import math
import sys
import threading

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.action import ActionServer, CancelResponse
from rclpy.exceptions import ParameterException
from rclpy.validate_full_topic_name import validate_full_topic_name
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from toe_msgs.action import OptimizeStiffness
from toe_msgs.msg import GaitEvent, ImpedanceSchedule
from toe_msgs.msg import StiffnessSchedule, StiffnessSetpoint
from toe_msgs.srv import GetStiffness, SetSubject

from .errors import ToeOptError
from .node_main import run_node
from .stamps import stamp_to_s
from .event_codes import EventClock
from .tuning.schedule import Schedule
from .tuning.spring_catalogue import default_springs_path, load_springs
from .solutions.solution_cache import SolutionCache
from .solve_worker import SolveWorker
from .collocation.transcription import SolveOptions
from .optimizer_action import OptimizeAction
from .optimizer_messages import LATCHED, setpoint_msg
from .optimizer_worker_events import WorkerEvents
from .optimizer_requests import JobState, checked_damping, default_cache, toe_for
from .optimizer_services import StiffnessServices
from .optimizer_solutions import CachedSolutions


class OptimizerNode(WorkerEvents, OptimizeAction, CachedSolutions, StiffnessServices, Node):

    def __init__(self):
        super().__init__('toe_optimizer')
        self.declare_parameter('model', '9link')
        self.declare_parameter('toe_model', 'per-domain')
        self.declare_parameter('height_m', 1.83)
        self.declare_parameter('mass_kg', 80.0)
        self.declare_parameter('nodes_per_domain', 11)
        self.declare_parameter('max_iter', 3000)
        self.declare_parameter('cache_dir', '')
        self.declare_parameter('spring_catalogue', '')
        self.declare_parameter('events_topic', '/gait_events/events')
        self.declare_parameter('damping_nm_s_per_rad', 0.0)
        self.declare_parameter('speed_m_s', 0.0)
        self.declare_parameter('sequence', 'paper')
        gp = lambda n: self.get_parameter(n).value                      # noqa: E731
        self._lock = threading.Lock()
        self._schedule: Schedule | None = None
        self._schedule_path: str | None = None
        self._state = 'starting'
        self._last_problem = ''
        self._last_iteration = (0, math.nan, math.nan)
        self._jobs: dict[int, JobState] = {}
        self._ids = itertools.count(1)
        self._damping = checked_damping(gp('damping_nm_s_per_rad'))
        self._worker_restarts = 0
        self._goal_running = False
        self._own_param_update = False

        model = str(gp('model'))
        opts = SolveOptions(nodes_per_domain=int(gp('nodes_per_domain')),
                            max_iter=int(gp('max_iter')),
                            toe=toe_for(model, str(gp('toe_model'))))
        self._toe_default = str(gp('toe_model'))
        self._base_options = opts              # requests change the subject, never these
        self._speed_default = float(gp('speed_m_s'))
        self._sequence_default = str(gp('sequence'))
        if not model:
            raise ValueError('parameter model is empty; expected 7link or 9link')
        self._request = self._request_from(gp('height_m'), gp('mass_kg'), model)  # ValueError
        topic = str(gp('events_topic'))
        try:
            validate_full_topic_name(self.resolve_topic_name(topic))
        except Exception as exc:                           # noqa: BLE001 - rclpy's own types
            raise ValueError(f'events_topic {topic!r} is not a valid topic name') from exc
        self._cache = SolutionCache(gp('cache_dir') or default_cache())
        self._springs = load_springs(gp('spring_catalogue') or default_springs_path())
        self.add_on_set_parameters_callback(self._on_params)

        cb = ReentrantCallbackGroup()
        # the action's execute coroutine waits cooperatively on this 20 Hz tick, so one
        # executor thread serves everything and services never queue behind a solve
        self._tick_waiters: list[Future] = []
        # timers on the steady clock: with use_sim_time and no /clock a ROS-time timer never
        # fires, which froze goals and /diagnostics
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.05, self._on_tick, callback_group=cb, clock=steady)
        self._pub_schedule = self.create_publisher(StiffnessSchedule, '~/stiffness_schedule',
                                                   LATCHED)
        self._pub_impedance = self.create_publisher(ImpedanceSchedule, '~/impedance_states',
                                                    LATCHED)
        self._pub_active = self.create_publisher(StiffnessSetpoint, '~/active_setpoint', 10)
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._event_clock = EventClock()    # late events (out of time order) move nothing
        self.create_subscription(GaitEvent, gp('events_topic'), self._on_event, 100,
                                 callback_group=cb)
        self.create_service(GetStiffness, '~/get_stiffness', self._on_get, callback_group=cb)
        self.create_service(SetSubject, '~/set_subject', self._on_set_subject,
                            callback_group=cb)
        self._action = ActionServer(self, OptimizeStiffness, '~/optimize', self._execute,
                                    goal_callback=self._on_goal,
                                    cancel_callback=lambda _: CancelResponse.ACCEPT,
                                    callback_group=cb)
        self.create_timer(1.0, self._publish_diagnostics, callback_group=cb, clock=steady)

        self._worker = SolveWorker(self._cache.directory)
        self._pump = threading.Thread(target=self._pump_events, name='solver-events',
                                      daemon=True)
        self._pump.start()
        self.get_logger().info(f'solutions cache {self._cache.directory}')
        if self._adopt_cached(self._request) is None:
            self._start_job(self._request, warm_from=None)

    def _on_params(self, params) -> SetParametersResult:
        fixed = {'model', 'toe_model', 'nodes_per_domain', 'max_iter', 'cache_dir',
                 'spring_catalogue', 'events_topic', 'speed_m_s', 'sequence'}
        damping = None
        for p in params:
            if p.name in ('height_m', 'mass_kg') and self._own_param_update:
                continue                          # the node reporting its current subject
            if p.name in fixed or p.name in ('height_m', 'mass_kg'):
                return SetParametersResult(
                    successful=False,
                    reason=f'{p.name} is read at start-up; change the subject with ~/set_subject')
            if p.name == 'damping_nm_s_per_rad':
                try:
                    damping = checked_damping(p.value)
                except ValueError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
        if damping is not None and damping != self._damping:
            self._damping = damping
            with self._lock:
                sched = self._schedule
            if sched is not None:                 # latched topics carry the new damping
                self._publish_schedule(sched)
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ callbacks
    def _on_event(self, msg: GaitEvent) -> None:
        sched = self._schedule
        if sched is None:
            return
        try:
            sp = sched.by_gait_event(msg.side, msg.type)
        except LookupError as exc:
            self.get_logger().warning(f'ignored gait event: {exc}')
            return
        if sp is None:
            return
        stamp = stamp_to_s(msg.header.stamp)
        if not self._event_clock.fresh(stamp):
            self.get_logger().debug(f'late gait event ({stamp:.3f} s, after '
                                    f'{self._event_clock.latest:.3f} s): ignored')
            return
        self._pub_active.publish(setpoint_msg(sp, self._damping))

    def destroy_node(self):
        self._state = 'stopped'
        self._worker.stop()
        super().destroy_node()


def main(args=None) -> int:
    return run_node('toe_optimizer', OptimizerNode,
                    (ValueError, OSError, ToeOptError, ParameterException), args)


if __name__ == '__main__':
    sys.exit(main())
