"""The optimizer node's solutions: the cache (or the shipped reference) answering a request,
the schedule built from a solution, and what the node publishes about it (the latched
schedule and impedance states, 1 Hz diagnostics). A mixin of :class:`OptimizerNode`; it uses
the node's ``_cache``, ``_springs``, ``_damping``, ``_lock``, publishers and state."""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray
from toe_msgs.msg import ImpedanceSchedule, ImpedanceState

from .collocation.transcription import SolveOptions
from .model.walker import Walker
from .optimizer_messages import schedule_msg, solver_status
from .optimizer_requests import Request
from .solutions.reference import load_reference
from .solutions.solution import StepSolution
from .solutions.solution_cache import CacheCorrupt, solution_key
from .tuning.schedule import Schedule, build_schedule


class CachedSolutions:
    """Cached answers to requests, and their publication (N m/rad throughout)."""

    def _cached(self, key: str, model: str, toe: str,
                sequence: str = 'paper') -> StepSolution | None:
        """A cached solution, or the shipped reference when it answers exactly this key (the
        paper's formulation in the reference's own contact sequence)."""
        try:
            sol = self._cache.load(key)
        except CacheCorrupt as exc:
            self.get_logger().error(str(exc))
            sol = None
        if sol is not None:
            return sol
        ref = load_reference(model, toe, sequence)
        if ref is None:
            return None
        # the reference answers the request solved with default options on its own mesh
        ref_opts = SolveOptions(nodes_per_domain=ref.traj.q[0].shape[1], toe=toe,
                                sequence=sequence)
        if solution_key(ref.params, ref_opts) != key:
            return None
        self._cache.store(key, ref, Walker(ref.params))
        self.get_logger().info(f'seeded the cache with the shipped {toe} reference solution')
        return self._cache.load(key)

    def _adopt_cached(self, req: Request) -> Schedule | None:
        """Publish the cached answer to ``req``; its schedule, or None when not cached."""
        key, pkey = req.key(), req.passive_key()
        seq = req.options.sequence
        sol = self._cached(key, req.model, req.options.toe, seq)
        passive = self._cached(pkey, req.model, 'passive', seq) if pkey else None
        if sol is None or (pkey and passive is None):
            return None
        sched = self._adopt(sol, key, self._cache.path(key), passive)
        self.get_logger().info(f'loaded cached solution {key}')
        return sched

    def _adopt(self, sol: StepSolution, key: str, path: str,
               passive: StepSolution | None = None) -> Schedule:
        for s in (sol, passive):
            if s is not None and s.verification is None:    # an entry saved without its check
                s.verify()
        sched = build_schedule(sol, Walker(sol.params), key, self._springs, self._damping,
                               passive)
        with self._lock:
            self._schedule, self._schedule_path = sched, path
            self._state = 'idle'
        self._publish_schedule(sched)
        return sched

    def _publish_schedule(self, s: Schedule) -> None:
        stamp = self.get_clock().now().to_msg()
        self._pub_schedule.publish(schedule_msg(s, stamp, self._damping))
        imp = ImpedanceSchedule(solution_id=s.solution_id)
        imp.header.stamp = self.get_clock().now().to_msg()
        imp.states = [ImpedanceState(name=st.name, stiffness=st.stiffness_nm_per_rad,
                                     equilibrium_angle=st.equilibrium_angle_rad,
                                     damping=self._damping, phase_start=st.phase_start,
                                     phase_end=st.phase_end) for st in s.impedance]
        self._pub_impedance.publish(imp)

    def _publish_diagnostics(self) -> None:
        with self._lock:
            sched, state = self._schedule, self._state
        st = solver_status(f'{self.get_name()}: solver', sched, state, self._last_problem,
                           self._last_iteration)
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._pub_diag.publish(arr)
