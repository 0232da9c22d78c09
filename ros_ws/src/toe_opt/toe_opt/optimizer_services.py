"""The optimizer node's services: ``~/get_stiffness`` (by domain, phase or event) and
``~/set_subject`` (answers at once; a solve runs in the worker), and the requests they make
from a call's fields on top of the node's parameters. A mixin of :class:`OptimizerNode`; it
uses the node's schedule, worker and parameters. Stiffness in N m/rad."""
from __future__ import annotations

import math
from dataclasses import replace

from toe_msgs.srv import GetStiffness, SetSubject

from .optimizer_messages import setpoint_msg
from .optimizer_requests import Request, gait_options, toe_for, validate


class StiffnessServices:
    """Service callbacks and the requests they make."""

    def _on_get(self, req: GetStiffness.Request, res: GetStiffness.Response):
        sched = self._schedule
        if sched is None:
            res.success, res.message = False, f'no stiffness schedule yet ({self._state})'
            return res
        try:
            if req.selector == GetStiffness.Request.BY_DOMAIN:
                sp = sched.by_domain(req.domain_index)
            elif req.selector == GetStiffness.Request.BY_PHASE:
                sp = sched.by_phase(req.phase)
            elif req.selector == GetStiffness.Request.BY_EVENT:
                sp = sched.by_event(req.event)
            else:
                raise LookupError(f'unknown selector {req.selector} (0 domain, 1 phase, 2 event)')
        except LookupError as exc:
            res.success, res.message = False, str(exc)
            return res
        res.success = True
        res.message = '' if sp.defined else (
            f'stiffness not identified in {sp.name} (toe angle ~ 0, a negative -tau/theta or '
            f'no toe joint): sent the nearest defined domain\'s value')
        res.stiffness, res.equilibrium_angle = sp.stiffness_nm_per_rad, sp.equilibrium_angle_rad
        res.damping = self._damping
        res.setpoint = setpoint_msg(sp, self._damping)
        res.solution_id = sched.solution_id
        return res

    def _request_from(self, height, mass, model, nodes=0, toe='', speed=0.0,
                      sequence='') -> Request:
        """A request from a service call or goal: its own options on top of the node's
        parameters (a goal's mesh, speed or sequence never carries over to later requests)."""
        model = model or self._request.model
        base = self._base_options
        opts = base if not nodes else replace(base, nodes_per_domain=int(nodes))
        opts = replace(opts, toe=toe_for(model, toe or self._toe_default))
        if isinstance(speed, float) and math.isnan(speed):
            raise ValueError('speed_m_s is NaN (0: the node default)')
        opts, v = gait_options(opts, model, sequence or self._sequence_default,
                               float(speed) or self._speed_default)
        req = Request(model, float(height), float(mass), opts, v)
        validate(req)
        return req

    def _warm_path(self, req: Request) -> str | None:
        with self._lock:
            sched, path = self._schedule, self._schedule_path
        return path if sched is not None and sched.model == req.model else None

    def _on_set_subject(self, req: SetSubject.Request, res: SetSubject.Response):
        try:
            r = self._request_from(req.subject.height_m, req.subject.mass_kg, req.model,
                                   toe=req.toe_model, speed=req.speed_m_s)
        except ValueError as exc:
            res.success, res.message = False, str(exc)
            return res
        if not self._worker_ok():
            res.success, res.message = False, f'solver unavailable ({self._state}); not accepted'
            return res
        self._request = r
        self._report_subject(r)
        res.solution_id = r.key()
        if self._adopt_cached(r) is not None:
            res.success, res.cached, res.message = True, True, 'cached solution published'
            return res
        self._start_job(r, self._warm_path(r))
        res.success, res.cached = True, False
        res.message = 'optimisation started; the schedule is published when it converges'
        return res

    def _report_subject(self, req: Request) -> None:
        """Keep the height_m / mass_kg parameters equal to the subject being served."""
        from rclpy.parameter import Parameter
        self._own_param_update = True
        try:
            self.set_parameters([Parameter('height_m', value=float(req.height_m)),
                                 Parameter('mass_kg', value=float(req.mass_kg))])
        finally:
            self._own_param_update = False
