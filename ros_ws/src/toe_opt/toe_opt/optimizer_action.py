"""The optimizer node's ``~/optimize`` action: one goal at a time, feedback per IPOPT
iteration, cancellable; the execute coroutine waits on the node's 20 Hz tick so that one
executor thread serves everything. A mixin of :class:`OptimizerNode`."""
from __future__ import annotations

from rclpy.action import GoalResponse
from rclpy.task import Future
from toe_msgs.action import OptimizeStiffness

from .optimizer_messages import schedule_msg


class OptimizeAction:
    """Needs the node's ``_request_from``, ``_adopt_cached``, ``_start_job``, ``_warm_path``,
    ``_report_subject``, ``_worker``, ``_worker_ok``, ``_lock`` and ``_tick_waiters``."""

    def _on_goal(self, goal) -> GoalResponse:
        try:
            self._request_from(goal.subject.height_m, goal.subject.mass_kg, goal.model,
                               goal.nodes_per_domain, goal.toe_model, goal.speed_m_s,
                               goal.sequence)
        except ValueError as exc:
            self.get_logger().warning(f'optimize goal rejected: {exc}')
            return GoalResponse.REJECT
        if not self._worker_ok():
            self.get_logger().warning(f'optimize goal rejected: solver unavailable '
                                      f'({self._state})')
            return GoalResponse.REJECT
        with self._lock:
            if self._goal_running:
                # one goal at a time: a second one would queue behind the first in the
                # single solver process, and its cancel could not reach it
                self.get_logger().warning('optimize goal rejected: another goal is running')
                return GoalResponse.REJECT
            self._goal_running = True
        return GoalResponse.ACCEPT

    def _on_tick(self) -> None:
        waiters, self._tick_waiters = self._tick_waiters, []
        for f in waiters:
            f.set_result(None)

    async def _tick(self) -> None:
        f = Future()
        self._tick_waiters.append(f)
        await f

    async def _execute(self, goal_handle):
        try:
            return await self._run_goal(goal_handle)
        finally:
            with self._lock:
                self._goal_running = False

    async def _run_goal(self, goal_handle):
        g = goal_handle.request
        result = OptimizeStiffness.Result()
        r = self._request_from(g.subject.height_m, g.subject.mass_kg, g.model, g.nodes_per_domain,
                               g.toe_model, g.speed_m_s, g.sequence)
        self._request = r
        self._report_subject(r)
        cached = self._adopt_cached(r)
        if cached is not None:
            # the same subject, model and options were solved before: the answer is that
            # solution (a re-solve from the same start would repeat it)
            result.success, result.message = True, 'cached solution'
            result.schedule = schedule_msg(cached, self.get_clock().now().to_msg(),
                                           self._damping)
            goal_handle.succeed()
            return result
        state = self._start_job(r, self._warm_path(r) if g.warm_start else None)
        sent = 0
        cancel_sent = False
        while not state.done.is_set():
            await self._tick()
            if goal_handle.is_cancel_requested and not cancel_sent:
                self._worker.cancel(state.job.job_id)
                cancel_sent = True
            while sent < len(state.feedback):
                it, cost, inf = state.feedback[sent]
                sent += 1
                goal_handle.publish_feedback(OptimizeStiffness.Feedback(
                    iteration=int(it), objective=float(cost), infeasibility=float(inf)))
        kind = state.outcome[0]
        if kind == 'done' and self._schedule is not None \
                and self._schedule.solution_id == state.job.key:
            result.success, result.message = True, 'converged'
            result.schedule = schedule_msg(self._schedule, self.get_clock().now().to_msg(),
                                           self._damping)
            goal_handle.succeed()
            return result
        result.success = False
        result.message = {'failed': lambda: f'IPOPT {state.outcome[2]}; last good schedule kept',
                          'cancelled': lambda: 'cancelled; last good schedule kept',
                          }.get(kind, lambda: f'error: {state.outcome[-1]}')()
        if kind == 'cancelled' or goal_handle.is_cancel_requested:
            goal_handle.canceled()
        else:
            goal_handle.abort()
        return result
