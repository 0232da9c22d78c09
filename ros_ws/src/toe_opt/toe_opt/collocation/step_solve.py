"""Running IPOPT on a built step NLP and unpacking its answer into a :class:`Trajectory`.

The solver itself is built (or fetched from memory and the disk cache) by
:mod:`.ipopt_solver`; this mixin of :class:`.transcription.StepProblem` starts it from the
problem's initial guess and multipliers and returns the trajectory in SI units (s, rad, m,
N, N m) with IPOPT's statistics.
"""
from __future__ import annotations

import time

import numpy as np

from .ipopt_solver import derivative_functions, solver_for
from .options import Trajectory


class SolveMixin:
    """``prepare`` and ``solve`` of :class:`.transcription.StepProblem`."""

    # ------------------------------------------------------------------ solver
    def _solver(self, warm: bool):
        """The cached IPOPT solver for this structure (ipopt_solver.solver_for)."""
        return solver_for(self, warm)

    def derivative_functions(self) -> dict:
        """nlp, grad_f, jac_g, hess_lag of this structure (ipopt_solver)."""
        return derivative_functions(self)

    def prepare(self, warm: bool | None = None, log=None) -> float:
        """Build (or fetch) the solver now (default: the kind the current initial guess
        needs, cold or warm); returns the seconds it took. ``log(str)``: progress lines
        while derivatives are built (a cold disk cache)."""
        t0 = time.perf_counter()
        solver_for(self, self._warm if warm is None else warm, log)
        return time.perf_counter() - t0

    # ------------------------------------------------------------------ solve
    def solve(self, callback=None):
        """Run IPOPT; returns (Trajectory, stats dict). Does not raise on failure.

        ``callback(iteration, cost, infeasibility)`` is called every IPOPT iteration
        (infeasibility: largest constraint violation); returning True stops the solve
        (status ``User_Requested_Stop``).
        """
        if self._x0 is None:
            raise RuntimeError('set an initial guess first (interpolation_guess / warm_start)')
        t0 = time.perf_counter()
        solver, cb = self._solver(self._warm)
        setup = time.perf_counter() - t0
        pv = self.parameter_values
        if self.toe.spring and self.spring.fixed:
            # start at the fixed spring (the rest of the guess as it is)
            self.opti.set_initial(self.opti.x, self._x0)
            self.opti.set_initial(self.toe.k_s, self.spring.k_lo / self.u_scale)
            self._x0 = self._initial_x()
        lbg, ubg = (np.array(b).ravel() for b in self._bounds(pv))
        args = {'x0': self._x0, 'p': pv, 'lbg': lbg, 'ubg': ubg}
        if self._warm and self._lam0 is not None:
            args['lam_g0'] = self._lam0
        cb.target, cb.iteration, cb.bounds = callback, -1, (lbg, ubg)
        t1 = time.perf_counter()
        try:
            r = solver(**args)
        finally:
            cb.target = None
        wall = time.perf_counter() - t1
        stats = solver.stats()
        x = np.array(r['x']).ravel()
        out = [np.array(v) for v in self._unpack(x, pv)]
        nd = len(self.domains)
        per = [out[7 * d:7 * d + 7] for d in range(nd)]
        impulses = [o.ravel() for o in out[7 * nd:-4]]
        durations = np.array([float(np.ravel(p[5])[0]) for p in per])
        t_start = np.concatenate([[0], np.cumsum(durations)[:-1]])
        traj = Trajectory(
            t=[ts + np.linspace(0, T, M) for ts, T, M in zip(t_start, durations, self.points)],
            q=[p[0] for p in per], dq=[p[1] for p in per], ddq=[p[2] for p in per],
            u=[p[3] for p in per], f=[p[4] for p in per], durations=durations,
            x=x, lam_g=np.array(r['lam_g']).ravel(), gamma=[p[6] for p in per],
            impulses=impulses, stiffness=out[-3].ravel() if self.toe.spring else None)
        g = np.array(r['g']).ravel()
        viol = float(np.max(np.concatenate([[0.0], lbg - g, g - ubg])))
        return traj, {
            'status': stats.get('return_status', 'unknown'),
            'success': bool(stats.get('success', False)),
            'iterations': int(stats.get('iter_count', -1)),
            'solve_time_s': wall,
            'setup_time_s': setup,
            'cost': float(np.ravel(out[-2])[0]),
            'correction_penalty': float(np.ravel(out[-1])[0]),
            # the objective's muscle work / m g [m] (positive, plus negative at its ratio)
            'charged_work_per_weight_m': float(np.ravel(out[-4])[0]),
            'max_constraint_violation': viol,
        }
