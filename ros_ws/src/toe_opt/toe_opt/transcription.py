"""Hybrid multi-domain direct collocation of one walking step (paper Eqs. 3-10), CasADi Opti.

Decision variables per domain: q, q', q'' and u at every collocation point, the forces of
the domain's contact constraints, and the domain duration; impulses at contact-creating
events. Constraints: Hermite-Simpson defects (Eq. 4), constrained dynamics (Eq. 7), friction
cone and unilateral normal forces (Eq. 8), impact maps at LHS and LTS (Eq. 9), periodicity
under the leg swap R and a minimum COM travel (Eq. 10), non-penetration of every contact point
that is not held, joint and torque bounds, and an upper bound on the step time.
Cost: Simpson-weighted sum of squared joint torques over the step, divided by m g (Eqs. 5-6).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .anthropometry import G, Anthropometry
from .gait_domains import Domain, domains_for
from .hermite_simpson import defects, simpson_weights
from .walker import CONTACT_POINTS, SIDES, Walker


@dataclass
class SolveOptions:
    """Transcription and solver options (SI units)."""

    nodes_per_domain: int = 11          # odd: 2K + 1 collocation points per domain
    min_travel_m: float = 0.6           # d_min of Eq. 10 (COM travel over the step)
    max_step_time_s: float = 0.7        # upper bound on the step duration
    min_domain_time_s: float = 0.02
    friction: float = 0.8
    torque_limit_nm: float = 400.0
    max_iter: int = 3000
    tol: float = 1e-6
    print_level: int = 0                # IPOPT print level (progress comes via callback)
    toe_stiffness_lock: bool = False    # 9-link: hold the toe joints at 0 (continuation)
    joint_bounds: dict = field(default_factory=lambda: {
        'pitch': (-0.6, 0.6), 'hip': (-1.2, 1.6), 'knee': (-2.2, 0.0),
        'ankle': (-0.9, 0.7), 'mtp': (-0.3, 1.2)})


@dataclass
class Trajectory:
    """Numeric solution, per domain arrays with one column per collocation point."""

    t: list[np.ndarray]
    q: list[np.ndarray]
    dq: list[np.ndarray]
    ddq: list[np.ndarray]
    u: list[np.ndarray]
    f: list[np.ndarray]
    durations: np.ndarray


class StepProblem:
    """The NLP of one periodic step for one walker."""

    def __init__(self, params: Anthropometry, options: SolveOptions | None = None):
        self.p = params
        self.opt = options or SolveOptions()
        if self.opt.nodes_per_domain < 3 or self.opt.nodes_per_domain % 2 == 0:
            raise ValueError('nodes_per_domain must be odd and >= 3')
        self.walker = Walker(params)
        self.domains: tuple[Domain, ...] = domains_for(params.model)
        self._build()

    # ------------------------------------------------------------------ helpers
    def _contact_terms(self, dom: Domain, q, dq):
        """Stacked constraint rows: (phi, J, Jdot dq) for the domain's active axes."""
        phis, Js, jds = [], [], []
        for c in dom.contacts:
            phi, J, jd = self.walker.contact(c.side, c.point)(q, dq)
            rows = [0, 1] if c.axes == 'xz' else [1]
            for r in rows:
                phis.append(phi[r]); Js.append(J[r, :]); jds.append(jd[r])
        return ca.vertcat(*phis), ca.vertcat(*Js), ca.vertcat(*jds)

    def _force_layout(self, dom: Domain):
        """Per side: indices of horizontal and of normal force components."""
        lay = {s: {'x': [], 'z': []} for s in SIDES}
        k = 0
        for c in dom.contacts:
            if c.axes == 'xz':
                lay[c.side]['x'].append(k); k += 1
            lay[c.side]['z'].append(k); k += 1
        return lay

    # ------------------------------------------------------------------ NLP
    def _build(self):
        w, opt, p = self.walker, self.opt, self.p
        nq, nu, M = w.nq, w.nu, opt.nodes_per_domain
        K = (M - 1) // 2
        ti = ca.Opti()
        self.opti = ti
        weights = simpson_weights(M)
        mg = p.total_mass * G
        self.f_scale, self.u_scale = mg, 0.1 * mg
        cost = 0
        self.vars = []
        Mf, hf = w.mass_matrix, w.bias
        names = w.coord_names
        for d, dom in enumerate(self.domains):
            nc = dom.n_constraints
            # forces and torques are optimised in units of body weight (m g) and of m g x 1 m /
            # 10, so that every decision variable is O(1) for IPOPT
            V = {'q': ti.variable(nq, M), 'dq': ti.variable(nq, M), 'ddq': ti.variable(nq, M),
                 'u_s': ti.variable(nu, M), 'f_s': ti.variable(nc, M), 'T': ti.variable()}
            V['u'], V['f'] = self.u_scale * V['u_s'], self.f_scale * V['f_s']
            self.vars.append(V)
            T = V['T']
            ti.subject_to(ti.bounded(opt.min_domain_time_s, T, opt.max_step_time_s))
            dt = T / K
            lay = self._force_layout(dom)
            # Corrections normal to the contact manifold, one per Hermite-Simpson equation of
            # each interval (rows: q interpolation, q' interpolation, q Simpson, q' Simpson).
            V['gamma'] = ti.variable(4 * nc, K)
            J_at = []
            for j in range(M):
                q, dq, ddq, u, f = V['q'][:, j], V['dq'][:, j], V['ddq'][:, j], V['u'][:, j], V['f'][:, j]
                phi, J, jd = self._contact_terms(dom, q, dq)
                J_at.append(J)
                ti.subject_to(Mf(q) @ ddq + hf(q, dq) - w.B @ u - J.T @ f == 0)
                # Contacts held at every point at all three levels: acceleration (fixes the
                # forces: index-1 dynamics), velocity and position (no drift). Point 0 inherits
                # position and velocity through continuity, impact map or periodicity. The
                # Hermite-Simpson cubic cannot follow a curved constraint manifold exactly, so
                # every defect of an interval gets a correction J^T gamma normal to the manifold
                # at the point it defines (projected collocation, cf. Posa, Kuindersma & Tedrake
                # 2016): the system stays square and gamma is the local integration error.
                ti.subject_to(J @ ddq + jd == 0)
                if j == 0:
                    phi0 = phi
                else:
                    ti.subject_to(phi - phi0 == 0)
                    ti.subject_to(J @ dq == 0)
                for s in SIDES:
                    if lay[s]['z']:
                        fz = sum(f[k] for k in lay[s]['z'])
                        for k in lay[s]['z']:
                            ti.subject_to(f[k] >= 0)
                        for k in lay[s]['x']:
                            ti.subject_to(ti.bounded(-opt.friction * fz, f[k], opt.friction * fz))
                held = {(c.side, c.point) for c in dom.contacts}
                for s in SIDES:
                    for pt in CONTACT_POINTS:
                        if (s, pt) not in held:
                            ti.subject_to(w.point_expr(q, s, pt)[1] >= 0)
                ti.subject_to(ti.bounded(-opt.torque_limit_nm, u, opt.torque_limit_nm))
                for i, n in enumerate(names[2:], start=2):
                    key = n.split('_', 1)[-1]
                    if key in opt.joint_bounds:
                        lo, hi = opt.joint_bounds[key]
                        ti.subject_to(ti.bounded(lo, q[i], hi))
                    if opt.toe_stiffness_lock and key == 'mtp':
                        ti.subject_to(q[i] == 0)
                cost += dt * weights[j] * ca.sumsqr(u) / mg
            for k in range(K):
                a, m, b = 2 * k, 2 * k + 1, 2 * k + 2
                X = ca.vertcat(V['q'], V['dq'])
                F = ca.vertcat(V['dq'], V['ddq'])
                e1, e2 = defects(X[:, a], X[:, m], X[:, b], F[:, a], F[:, m], F[:, b], dt)
                g = [V['gamma'][i * nc:(i + 1) * nc, k] for i in range(4)]
                Jm, Jb = J_at[m].T, J_at[b].T
                ti.subject_to(e1 - ca.vertcat(Jm @ g[0], Jm @ g[1]) == 0)
                ti.subject_to(e2 - ca.vertcat(Jb @ g[2], Jb @ g[3]) == 0)
        # events between domains
        self.impulses = []
        for d, dom in enumerate(self.domains[:-1]):
            A, Bv = self.vars[d], self.vars[d + 1]
            q_minus, dq_minus = A['q'][:, -1], A['dq'][:, -1]
            ti.subject_to(Bv['q'][:, 0] == q_minus)
            if dom.impact:
                for s, pt in dom.new_contacts:
                    ti.subject_to(w.point_expr(q_minus, s, pt)[1] == 0)
                nxt = self.domains[d + 1]
                _, Jn, _ = self._contact_terms(nxt, q_minus, dq_minus)
                lam = p.total_mass * ti.variable(nxt.n_constraints)    # in units of m x 1 m/s
                self.impulses.append(lam)
                ti.subject_to(Mf(q_minus) @ (Bv['dq'][:, 0] - dq_minus) - Jn.T @ lam == 0)
                ti.subject_to(Jn @ Bv['dq'][:, 0] == 0)
                for s, idx in self._force_layout(nxt).items():
                    for k in idx['z']:
                        ti.subject_to(lam[k] >= 0)
            else:
                ti.subject_to(Bv['dq'][:, 0] == dq_minus)
        # periodicity under leg swap, travel, step time
        R = w.relabel()
        q0, dq0 = self.vars[0]['q'][:, 0], self.vars[0]['dq'][:, 0]
        qe, dqe = self.vars[-1]['q'][:, -1], self.vars[-1]['dq'][:, -1]
        ti.subject_to((R @ qe)[1:] == q0[1:])
        ti.subject_to(R @ dqe == dq0)
        ti.subject_to(q0[0] == 0)
        ti.subject_to(w.com(qe)[0] - w.com(q0)[0] >= opt.min_travel_m)
        self.step_time = sum(V['T'] for V in self.vars)
        ti.subject_to(self.step_time <= opt.max_step_time_s)
        self.cost = cost
        ti.minimize(cost)

    # ------------------------------------------------------------------ guesses
    def interpolation_guess(self, step_length: float = 0.6, step_time: float = 0.6):
        """Generic guess: straight-line interpolation between a double-support-like start
        pose and its leg-swapped, shifted copy; durations split evenly."""
        w = self.walker
        q0 = w.standing_pose()
        i = w.index
        q0[i('r_hip')], q0[i('r_knee')] = 0.15, -0.05
        q0[i('l_hip')], q0[i('l_knee')], q0[i('l_ankle')] = -0.35, -0.3, 0.0
        q0[i('r_ankle')] = -0.1
        # put the right foot flat on the ground under the hip
        heel = np.array(w.contact('r', 'heel')(q0, 0 * q0)[0]).ravel()
        q0[0] -= heel[0]
        q0[1] -= heel[1]
        q1 = w.relabel() @ q0
        q1[0] += step_length
        n_dom = len(self.domains)
        T = step_time / n_dom
        M = self.opt.nodes_per_domain
        for d, V in enumerate(self.vars):
            s = (d + np.linspace(0, 1, M)) / n_dom
            Q = q0[:, None] + (q1 - q0)[:, None] * s[None, :]
            self.opti.set_initial(V['q'], Q)
            self.opti.set_initial(V['dq'], np.repeat(((q1 - q0) / step_time)[:, None], M, 1))
            self.opti.set_initial(V['ddq'], 0)
            self.opti.set_initial(V['u_s'], 0)
            normal = [k for idx in self._force_layout(self.domains[d]).values() for k in idx['z']]
            f0 = np.zeros(self.domains[d].n_constraints)
            f0[normal] = self.p.total_mass * G / max(1, len(normal))   # weight shared evenly
            self.opti.set_initial(V['f_s'], np.repeat(f0[:, None], M, 1) / self.f_scale)
            self.opti.set_initial(V['T'], T)

    def warm_start(self, traj: Trajectory):
        """Initial guess from an earlier solution of the same model and mesh."""
        for d, V in enumerate(self.vars):
            for k in ('q', 'dq', 'ddq'):
                self.opti.set_initial(V[k], getattr(traj, k)[d])
            self.opti.set_initial(V['u_s'], traj.u[d] / self.u_scale)
            self.opti.set_initial(V['f_s'], traj.f[d] / self.f_scale)
            self.opti.set_initial(V['T'], traj.durations[d])

    # ------------------------------------------------------------------ solve
    def solve(self, callback=None):
        """Run IPOPT; returns (Trajectory, stats dict). Does not raise on failure."""
        opts = {'expand': True, 'print_time': False,
                'ipopt': {'max_iter': self.opt.max_iter, 'tol': self.opt.tol,
                          'print_level': self.opt.print_level, 'mu_strategy': 'adaptive',
                          'linear_solver': 'mumps', 'sb': 'yes'}}
        self.opti.solver('ipopt', opts)
        if callback is not None:
            self.opti.callback(lambda it: callback(it, float(self.opti.debug.value(self.cost))))
        t0 = time.perf_counter()
        try:
            sol = self.opti.solve()
            val = sol.value
        except RuntimeError:
            val = self.opti.debug.value
        wall = time.perf_counter() - t0
        stats = self.opti.stats()
        durations = np.array([float(val(V['T'])) for V in self.vars])
        traj = Trajectory(
            t=[], q=[np.array(val(V['q'])).reshape(self.walker.nq, -1) for V in self.vars],
            dq=[np.array(val(V['dq'])).reshape(self.walker.nq, -1) for V in self.vars],
            ddq=[np.array(val(V['ddq'])).reshape(self.walker.nq, -1) for V in self.vars],
            u=[np.array(val(V['u'])).reshape(self.walker.nu, -1) for V in self.vars],
            f=[np.array(val(V['f'])).reshape(dom.n_constraints, -1)
               for V, dom in zip(self.vars, self.domains)],
            durations=durations)
        t_start = np.concatenate([[0], np.cumsum(durations)[:-1]])
        M = self.opt.nodes_per_domain
        traj.t = [ts + np.linspace(0, T, M) for ts, T in zip(t_start, durations)]
        return traj, {
            'status': stats.get('return_status', 'unknown'),
            'success': bool(stats.get('success', False)),
            'iterations': int(stats.get('iter_count', -1)),
            'solve_time_s': wall,
            'cost': float(val(self.cost)),
        }
