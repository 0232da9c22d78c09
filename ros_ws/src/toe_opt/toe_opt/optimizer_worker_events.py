"""The optimizer node's side of the solver process: jobs out, events in (its own thread),
and a new worker when the process dies. A mixin of :class:`OptimizerNode`."""
from __future__ import annotations

import rclpy

from .errors import ToeOptError
from .optimizer_requests import JobState, Request
from .solutions.solution import StepSolution
from .solve_worker import SolveJob, SolveWorker, job_options


class WorkerEvents:
    """Needs the node's ``_lock``, ``_jobs``, ``_ids``, ``_worker``, ``_cache``,
    ``_schedule``, ``_state``, ``_last_problem``, ``_last_iteration``, ``_worker_restarts``
    and ``_adopt``."""

    def _start_job(self, req: Request, warm_from: str | None) -> JobState:
        job = SolveJob(next(self._ids), req.key(), req.model, req.height_m, req.mass_kg,
                       job_options(req.options), warm_from, passive_key=req.passive_key(),
                       speed_m_s=req.speed_m_s)
        state = JobState(job)
        with self._lock:
            self._jobs[job.job_id] = state
            self._state = 'queued'
        self._worker.submit(job)
        gait = f'{req.options.sequence} sequence' + (
            f', {req.speed_m_s:.3f} m/s' if req.speed_m_s else '')
        self.get_logger().info(f'job {job.job_id}: {req.model} {req.height_m:.3f} m '
                               f'{req.mass_kg:.1f} kg ({gait}) -> solution {job.key}'
                               + (' (warm start)' if warm_from else ''))
        return state

    def _pump_events(self) -> None:
        """Worker events -> node state (runs in its own thread)."""
        while rclpy.ok():
            ev = self._worker.poll(0.2)
            if ev is None:
                if not self._worker.alive() and self._state not in ('stopped', 'worker died'):
                    self._on_worker_died()
                continue
            kind, job_id = ev[0], ev[1]
            state = self._jobs.get(job_id)
            if kind == 'progress':
                self._last_iteration = ev[2:5]
                if state is not None:
                    state.feedback.append(ev[2:5])
                continue
            if kind == 'started':
                self._state = 'solving'
                continue
            if state is None:
                continue
            if kind == 'done':
                path, summary, ppath = ev[2], ev[3], ev[4]
                try:
                    passive = StepSolution.load(ppath) if ppath else None
                    if state.job.passive_key and passive is None:
                        self.get_logger().warning(f'job {job_id}: no verified passive-spring '
                                                  'optimum; spring chosen from the push-off '
                                                  'setpoint')
                    self._adopt(StepSolution.load(path), state.job.key, path, passive)
                    self.get_logger().info(
                        f'job {job_id}: converged in {summary["iterations"]} iterations, '
                        f'{summary["solve_time_s"]:.1f} s; schedule {state.job.key} published')
                except ToeOptError as exc:
                    kind, ev = 'error', ('error', job_id, f'cannot load result: {exc}')
            if kind in ('failed', 'cancelled', 'error'):
                detail = {'failed': lambda: f'IPOPT {ev[2]}', 'cancelled': lambda: 'cancelled',
                          'error': lambda: ev[2].strip().splitlines()[-1]}[kind]()
                self._last_problem = f'job {job_id}: {detail}'
                keep = 'keeping the last good schedule' if self._schedule else 'no schedule yet'
                self.get_logger().warning(f'job {job_id} {kind}: {detail}; {keep}')
                self._state = 'idle' if self._schedule else 'no solution'
            state.outcome = ev
            state.done.set()

    MAX_WORKER_RESTARTS = 3

    def _worker_ok(self) -> bool:
        return self._state != 'worker died'

    def _on_worker_died(self) -> None:
        """The solver process is gone: every job it held fails now (goals end, nothing waits
        for ever); a new worker is started, at most MAX_WORKER_RESTARTS times, after which
        work is refused and /diagnostics reports ERROR."""
        code = self._worker.process.exitcode
        with self._lock:
            pending = [s for s in self._jobs.values() if not s.done.is_set()]
        for st in pending:
            st.outcome = ('error', st.job.job_id, f'solver process died (exit code {code})')
            st.done.set()
        self._last_problem = f'solver process died (exit code {code})'
        if self._worker_restarts >= self.MAX_WORKER_RESTARTS:
            self._state = 'worker died'
            self.get_logger().error(f'solver process died (exit code {code}) after '
                                    f'{self._worker_restarts} restarts; refusing new work')
            return
        self._worker_restarts += 1
        self._worker = SolveWorker(self._cache.directory)
        self._state = 'idle' if self._schedule else 'no solution'
        self.get_logger().error(f'solver process died (exit code {code}); '
                                f'{len(pending)} job(s) failed; restarted the solver '
                                f'({self._worker_restarts}/{self.MAX_WORKER_RESTARTS})')
