"""Hybrid multi-domain direct collocation of one walking step (paper Eqs. 3-10), CasADi + IPOPT.

Decision variables per domain: q, q', q'' and u at every collocation point, the forces of
the domain's contact constraints, the domain duration and the manifold corrections of the
Hermite-Simpson defects; impulses at contact-creating events. Constraints: Hermite-Simpson
defects (Eq. 4), constrained dynamics (Eq. 7), friction cone and unilateral normal forces
(Eq. 8), impact maps at LHS and LTS (Eq. 9), periodicity under the leg swap R and a minimum COM
travel (Eq. 10), non-penetration of every contact point that is not held, joint, acceleration
and torque bounds, and an upper bound on the step time.
Cost: Simpson-weighted sum of squared joint torques over the step, divided by m g (Eqs. 5-6),
plus a penalty on the manifold corrections (reported separately; the "cost" is the effort).

What holds where:

- **Exactly at every collocation point** (to IPOPT's tolerance): the equations of motion
  ``M q'' + h = B u + J^T F`` (so Newton's law for the whole body), the held contacts at
  position, velocity and acceleration level, the friction cone and ``F_n >= 0``, ground
  clearance of the free contact points, the joint and acceleration bounds.
- **To O(h^4) between the points**: the state follows the Hermite-Simpson cubic; the
  dynamics hold there only as well as the cubic approximates the true motion. Each defect
  has a correction ``J^T gamma`` normal to the contact manifold (projected collocation, Posa,
  Kuindersma & Tedrake 2016) because a cubic cannot follow a curved manifold exactly; the
  corrections are the local integration error. They are bounded (``gamma_limit_*``: 1 mm,
  1 mm/s) and charged in the cost: unbounded and free, they acted as impulses and the
  optimiser used them to carry the body (unexplained 1.6 m/s of whole-body velocity in one
  interval of the earlier formulation). Accelerations are bounded (300 rad/s^2, 30 m/s^2:
  above walking's, below the whip of a 0.2 kg swing toe the mesh cannot resolve), and the free
  contact points are kept above the ground, and the contact forces (quadratic between the points)
  inside the friction cone, at each interval's quarter points as well. The
  swinging foot clears the floor by ``swing_clearance_m`` (1 cm) in the first domain from its
  third point on; without that the optimum scuffed the toe back onto the floor after toe-off
  and glided the heel along it before heel strike, which no foot can do without tripping.
- **Checked, not assumed**: :mod:`toe_opt.verify` re-simulates every interval and checks
  momentum, energy and contacts between the points; a solution counts only if it passes.

The subject's height and mass are NLP *parameters*: one IPOPT solver (whose set-up, the
symbolic Hessian, is the expensive part) is built per model, mesh and options, cached in the
process and reused for every subject. Forces and torques are optimised in units of body
weight so that every decision variable is O(1).
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import casadi as ca
import numpy as np

from .anthropometry import G, Anthropometry
from .gait_domains import Domain, domains_for
from .nlp_derivatives import Block, NlpDerivatives
from .solver_cache import SolverCache, entry_key
from .hermite_simpson import defects, interpolate, quadratic, simpson_weights
from .toe_models import SpringSetting, ToeJoint
from .walker import CONTACT_POINTS, SIDES, Walker


@dataclass
class SolveOptions:
    """Transcription and solver options (SI units)."""

    nodes_per_domain: int = 11          # odd: 2K + 1 collocation points per domain
    min_travel_m: float = 0.6           # d_min of Eq. 10 (COM travel over the step)
    max_step_time_s: float = 0.7        # upper bound on the step duration
    min_domain_time_s: float = 0.02
    # per-domain minimum durations overriding min_domain_time_s, e.g. {'RHO_LHS': 0.1}
    min_domain_times: dict = field(default_factory=dict)
    friction: float = 0.8
    torque_limit_nm: float = 400.0
    max_iter: int = 3000
    max_wall_time_s: float = 0.0        # IPOPT wall-clock limit per solve (0: none)
    tol: float = 1e-6
    print_level: int = 0                # IPOPT print level (progress comes via callback)
    toe_stiffness_lock: bool = False    # 9-link: hold the toe joints at 0 (continuation)
    toe: str = 'actuated'               # toe model: actuated / passive / per-domain
    # manifold corrections gamma (see _interval_function): bounded by what Hermite-Simpson
    # integration error can be, and charged in the cost so that the optimiser gains nothing
    # from them (unbounded, they acted as free impulses)
    gamma_limit_m: float = 1e-3         # position rows [m]
    gamma_limit_m_s: float = 1e-3       # velocity rows [m/s]
    gamma_weight: float = 1e3           # cost weight on sum gamma^2 (gamma in m, m/s)
    # accelerations the mesh resolves (a 0.2 kg swing toe otherwise whips between points)
    max_joint_accel_rad_s2: float = 300.0   # pitch and joint angles
    max_base_accel_m_s2: float = 30.0       # hip point x, z
    # the swinging foot clears the floor in the first domain (from its third point on):
    # without it the effort optimum drags the toe and glides the heel along z = 0 (a trip)
    swing_clearance_m: float = 0.01
    # how the NLP's derivatives are made: 'blocks' (nlp_derivatives: each point and interval
    # Function differentiated once, a few seconds) or 'casadi' (CasADi differentiates the
    # whole SX-expanded NLP: the same numbers, about ten times the set-up)
    derivatives: str = 'blocks'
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
    x: np.ndarray | None = None        # the whole NLP decision vector (for exact warm starts)
    lam_g: np.ndarray | None = None    # constraint multipliers at the solution
    gamma: list[np.ndarray] | None = None      # manifold corrections per domain (4 nc x K)
    impulses: list[np.ndarray] | None = None   # per impact event, rows of the next domain [N s]
    stiffness: np.ndarray | None = None   # spring toe models: k [N m/rad] (1 or per domain)


class _Progress(ca.Callback):
    """IPOPT iteration callback: forwards (iteration, cost, primal infeasibility) to a Python
    function that may return True to stop the solve (cancellation)."""

    def __init__(self, nx: int, ng: int, np_: int):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.np_ = nx, ng, np_
        self.target = None
        self.bounds = (np.zeros(ng), np.zeros(ng))
        self.iteration = -1
        self.construct('toe_step_progress', {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return 'ret'

    def get_sparsity_in(self, i):
        n = ca.nlpsol_out(i)
        size = {'f': 1, 'x': self.nx, 'lam_x': self.nx, 'g': self.ng, 'lam_g': self.ng,
                'lam_p': self.np_}.get(n, 0)
        return ca.Sparsity.dense(size, 1) if size else ca.Sparsity(0, 0)

    def eval(self, arg):
        self.iteration += 1
        stop = False
        if self.target is not None:
            names = ca.nlpsol_out()
            g = np.array(arg[names.index('g')]).ravel()
            lbg, ubg = self.bounds
            inf = float(np.max(np.concatenate([[0.0], lbg - g, g - ubg])))
            stop = bool(self.target(self.iteration, float(arg[names.index('f')]), inf))
        return [1 if stop else 0]


# (structure key, warm) -> (nlpsol Function, _Progress); see StepProblem._solver
_SOLVERS: dict = {}


class StepProblem:
    """The NLP of one periodic step for one walker model; the subject is a parameter."""

    def __init__(self, params: Anthropometry, options: SolveOptions | None = None):
        self.opt = options or SolveOptions()
        if self.opt.nodes_per_domain < 3 or self.opt.nodes_per_domain % 2 == 0:
            raise ValueError('nodes_per_domain must be odd and >= 3')
        self.domains: tuple[Domain, ...] = domains_for(params.model)
        self._subject = ca.SX.sym('subject', 2)            # [height m, mass kg]
        self._template = params
        self.sym_walker = Walker(params.symbolic(self._subject[0], self._subject[1]),
                                 self._subject)
        self.set_subject(params)
        self._x0 = None
        self._lam0 = None
        self._warm = False
        self.fix_gait()
        self.fix_stiffness()
        self._build()

    # ------------------------------------------------------------------ subject
    def _overrides(self, params: Anthropometry) -> tuple:
        table = Anthropometry.from_subject(params.height_m, params.mass_kg, params.model)
        return tuple((k, v) for k, v in params.to_dict().items()
                     if k not in ('height_m', 'mass_kg') and getattr(table, k) != v)

    def set_subject(self, params: Anthropometry) -> None:
        """Switch to another subject of the same model (same overridden fields)."""
        if params.model != self._template.model or \
                self._overrides(params) != self._overrides(self._template):
            raise ValueError('set_subject: a different model or different overridden '
                             'parameters need a new StepProblem')
        self.p = params
        self.walker = Walker(params)
        mg = params.total_mass * G
        self.f_scale, self.u_scale = mg, 0.1 * mg      # numeric, for guesses

    @property
    def subject_values(self) -> np.ndarray:
        return np.array([self.p.height_m, self.p.mass_kg])

    @property
    def parameter_values(self) -> np.ndarray:
        """NLP parameters: [height m, mass kg, travel lo, travel hi m, step time lo, hi s,
        then the toe model's (toe_models.ToeJoint)]."""
        return np.concatenate([self.subject_values, self._gait, self._toe])

    def fix_stiffness(self, k_nm_per_rad: float | None = None) -> None:
        """Spring toe models: hold k at a value [N m/rad], or None for k free in [0, K_MAX].
        An NLP parameter: no new solver is built."""
        self.spring = SpringSetting.at(k_nm_per_rad)
        self._toe = ToeJoint.parameter_values(self.spring)

    def fix_gait(self, travel_m: float | None = None, step_time_s: float | None = None):
        """Hold the COM travel and / or the step time at a value (a cost-landscape point);
        None restores the options' bounds (travel >= min_travel_m, time <= max_step_time_s).
        Gait bounds are NLP parameters: no new solver is built."""
        L_lo, L_hi = (self.opt.min_travel_m, 10.0) if travel_m is None else (travel_m,) * 2
        T_lo, T_hi = (0.0, self.opt.max_step_time_s) if step_time_s is None \
            else (step_time_s,) * 2
        self._gait = np.array([L_lo, L_hi, T_lo, T_hi], float)

    # ------------------------------------------------------------------ helpers
    def _contact_terms(self, dom: Domain, q, dq):
        """Stacked constraint rows: (phi, J, Jdot dq) for the domain's active axes (SX, with
        the symbolic walker)."""
        phis, Js, jds = [], [], []
        for c in dom.contacts:
            phi, J, jd = self.sym_walker.contact(c.side, c.point)(q, dq, self._subject)
            rows = [0, 1] if c.axes == 'xz' else [1]
            for r in rows:
                phis.append(phi[r]); Js.append(J[r, :]); jds.append(jd[r])
        return ca.vertcat(*phis), ca.vertcat(*Js), ca.vertcat(*jds)

    def _weight(self):
        """Symbolic m g [N] of the walker (SX of the subject)."""
        return self.sym_walker.p.total_mass * G

    def _point_function(self, dom: Domain) -> ca.Function:
        """One collocation point of a domain, in scaled variables (u_s, f_s).

        Outputs: dynamics residual (Eq. 7, in units of m g), acceleration-level contact
        residual, contact positions phi, contact velocities, and expressions that must be
        >= 0 (unilateral normal forces, friction cone, swing-point non-penetration).
        Contacts are held at every point at all three levels: acceleration fixes the forces
        (index-1 dynamics), velocity and position keep the mesh from drifting.
        """
        w, opt, s = self.sym_walker, self.opt, self._subject
        q, dq, ddq = (ca.SX.sym(n, w.nq) for n in ('q', 'dq', 'ddq'))
        us, fs = ca.SX.sym('u', w.nu), ca.SX.sym('f', dom.n_constraints)
        mg = self._weight()
        u, f = 0.1 * mg * us, mg * fs
        phi, J, jd = self._contact_terms(dom, q, dq)
        dyn = (w.mass_matrix(q, s) @ ddq + w.bias(q, dq, s) - w.B @ u - J.T @ f) / mg
        ineq = []
        for idx in dom.force_layout().values():
            if idx['z']:
                fz = sum(fs[k] for k in idx['z'])
                ineq += [fs[k] for k in idx['z']]
                for k in idx['x']:
                    ineq += [opt.friction * fz - fs[k], opt.friction * fz + fs[k]]
        held = {(c.side, c.point) for c in dom.contacts}
        ineq += [w.point_expr(q, side, pt)[1] for side in SIDES for pt in CONTACT_POINTS
                 if (side, pt) not in held]
        return ca.Function(f'point_{dom.name}', [q, dq, ddq, us, fs, s],
                           [dyn, J @ ddq + jd, phi, J @ dq, ca.vertcat(*ineq)])

    def _interval_function(self, dom: Domain) -> ca.Function:
        """Hermite-Simpson defects of one interval with manifold corrections.

        The cubic cannot follow a curved contact manifold exactly, so each defect gets a
        correction J^T gamma normal to the manifold at the point it defines (rows of gamma:
        q interpolation, q' interpolation, q Simpson, q' Simpson; projected collocation, cf.
        Posa, Kuindersma & Tedrake 2016). With contacts held at every point the system stays
        square and gamma is the local integration error.
        """
        w, nc = self.sym_walker, dom.n_constraints
        names = ('qa', 'va', 'aa', 'qm', 'vm', 'am', 'qb', 'vb', 'ab')
        sym = {k: ca.SX.sym(k, w.nq) for k in names}
        gam, dt = ca.SX.sym('gamma', 4 * nc), ca.SX.sym('dt')
        X = [ca.vertcat(sym['q' + p], sym['v' + p]) for p in 'amb']
        F = [ca.vertcat(sym['v' + p], sym['a' + p]) for p in 'amb']
        e1, e2 = defects(X[0], X[1], X[2], F[0], F[1], F[2], dt)
        Jm = self._contact_terms(dom, sym['qm'], sym['vm'])[1].T
        Jb = self._contact_terms(dom, sym['qb'], sym['vb'])[1].T
        g = [gam[i * nc:(i + 1) * nc] for i in range(4)]
        res = ca.vertcat(e1 - ca.vertcat(Jm @ g[0], Jm @ g[1]),
                         e2 - ca.vertcat(Jb @ g[2], Jb @ g[3]))
        # free contact points stay above the ground at the quarter points too (the cubic
        # between the points otherwise lets a swing toe dip a few mm into the floor)
        held = {(c.side, c.point) for c in dom.contacts}
        clear = [w.point_expr(interpolate(sym['qa'], sym['va'], sym['vm'], sym['vb'], dt, s),
                              side, pt)[1]
                 for s in (0.25, 0.75) for side in SIDES for pt in CONTACT_POINTS
                 if (side, pt) not in held]
        return ca.Function(f'interval_{dom.name}', [sym[k] for k in names] + [gam, dt,
                                                                              self._subject],
                           [res, ca.vertcat(*clear)])

    # ------------------------------------------------------------------ NLP
    def _build(self):
        sw, opt = self.sym_walker, self.opt
        nq, nu, M = sw.nq, sw.nu, opt.nodes_per_domain
        K = (M - 1) // 2
        ti = ca.Opti()
        self.opti = ti
        # [height, mass, travel lo, hi, step time lo, hi, toe model's]
        P = ti.parameter(6 + ToeJoint.N_PARAMS)
        S = P[0:2]
        self._S = S
        mg = ca.Function('mg', [self._subject], [self._weight()])(S)
        self.toe = toe = ToeJoint(opt.toe, sw.coord_names, len(self.domains), ti, P[6:], mg)
        charged = toe.charged(nu)
        weights = ca.DM(simpson_weights(M)).T
        cost, penalty = 0, 0
        self.vars = []
        self.blocks: list[Block] = []       # mapped point / interval calls (nlp_derivatives)
        names = sw.coord_names
        for d, dom in enumerate(self.domains):
            nc = dom.n_constraints
            V = {'q': ti.variable(nq, M), 'dq': ti.variable(nq, M), 'ddq': ti.variable(nq, M),
                 'u_s': ti.variable(nu, M), 'f_s': ti.variable(nc, M), 'T': ti.variable(),
                 'gamma': ti.variable(4 * nc, K)}
            V['u'], V['f'] = 0.1 * mg * V['u_s'], mg * V['f_s']
            self.vars.append(V)
            T = V['T']
            ti.subject_to(ti.bounded(opt.min_domain_times.get(dom.name, opt.min_domain_time_s),
                                     T, P[5]))
            dt = T / K
            # every point at once: one SX function per domain mapped over the mesh, so CasADi
            # differentiates one point and one interval rather than the whole NLP
            args = [V['q'], V['dq'], V['ddq'], V['u_s'], V['f_s'], S]
            fn = self._point_function(dom)
            dyn, acc, phi, vel, ineq = outs = fn.map(M)(*args)
            self.blocks.append(Block(fn, M, args, list(outs)))
            ti.subject_to(ca.vec(dyn) == 0)
            ti.subject_to(ca.vec(acc) == 0)
            # point 0 inherits position and velocity (continuity, impact map or periodicity)
            ti.subject_to(ca.vec(phi[:, 1:] - ca.repmat(phi[:, 0], 1, M - 1)) == 0)
            ti.subject_to(ca.vec(vel[:, 1:]) == 0)
            if ineq.shape[0]:
                ti.subject_to(ca.vec(ineq) >= 0)
            # contact forces vary quadratically between the points: normal force and friction
            # cone hold at the quarter points too (linear in the forces; a stiff toe spring
            # otherwise lets the toe-tip force swing negative between the points)
            fa, fm, fb = V['f_s'][:, 0:-1:2], V['f_s'][:, 1::2], V['f_s'][:, 2::2]
            for sq in (0.25, 0.75):
                fq = quadratic(fa, fm, fb, sq)
                for idx in dom.force_layout().values():
                    if idx['z']:
                        fz = sum(fq[k, :] for k in idx['z'])
                        for k in idx['z']:
                            ti.subject_to(ca.vec(fq[k, :]) >= 0)
                        for k in idx['x']:
                            ti.subject_to(ca.vec(opt.friction * fz - fq[k, :]) >= 0)
                            ti.subject_to(ca.vec(opt.friction * fz + fq[k, :]) >= 0)
            if d == 0 and opt.swing_clearance_m > 0:
                swing = [sd for sd in SIDES if all(c.side != sd for c in dom.contacts)]
                for sd in swing:
                    for pt in CONTACT_POINTS:
                        for j in range(2, M):
                            z = sw.contact(sd, pt)(V['q'][:, j], V['dq'][:, j], S)[0][1]
                            ti.subject_to(z >= opt.swing_clearance_m)
            ti.subject_to(ti.bounded(-opt.torque_limit_nm, ca.vec(V['u']), opt.torque_limit_nm))
            for i, n in enumerate(names[2:], start=2):
                key = n.split('_', 1)[-1]
                if key in opt.joint_bounds:
                    lo, hi = opt.joint_bounds[key]
                    ti.subject_to(ti.bounded(lo, V['q'][i, :].T, hi))
                if opt.toe_stiffness_lock and key == 'mtp':
                    ti.subject_to(V['q'][i, :].T == 0)
            toe.constrain(ti, d, V['u_s'], V['q'])
            cost += dt * ca.sum2(ca.sum1(V['u'][charged, :] ** 2) * weights) / mg
            a_lim = np.r_[[opt.max_base_accel_m_s2] * 2, [opt.max_joint_accel_rad_s2] * (nq - 2)]
            ti.subject_to(ti.bounded(-ca.repmat(a_lim, 1, M), V['ddq'], ca.repmat(a_lim, 1, M)))
            g_lim = np.r_[[opt.gamma_limit_m] * nc, [opt.gamma_limit_m_s] * nc,
                          [opt.gamma_limit_m] * nc, [opt.gamma_limit_m_s] * nc]
            ti.subject_to(ti.bounded(-ca.repmat(g_lim, 1, K), V['gamma'], ca.repmat(g_lim, 1, K)))
            penalty += opt.gamma_weight * ca.sumsqr(V['gamma'])
            args = [V['q'][:, 0:-1:2], V['dq'][:, 0:-1:2], V['ddq'][:, 0:-1:2],
                    V['q'][:, 1::2], V['dq'][:, 1::2], V['ddq'][:, 1::2],
                    V['q'][:, 2::2], V['dq'][:, 2::2], V['ddq'][:, 2::2], V['gamma'], dt, S]
            fn = self._interval_function(dom)
            e, clear = outs = fn.map(K)(*args)
            self.blocks.append(Block(fn, K, args, list(outs)))
            ti.subject_to(ca.vec(e) == 0)
            if clear.shape[0]:
                ti.subject_to(ca.vec(clear) >= 0)
        # events between domains
        self.impulses = []
        mtot = mg / G
        for d, dom in enumerate(self.domains[:-1]):
            A, Bv = self.vars[d], self.vars[d + 1]
            q_minus, dq_minus = A['q'][:, -1], A['dq'][:, -1]
            ti.subject_to(Bv['q'][:, 0] == q_minus)
            if dom.impact:
                for s, pt in dom.new_contacts:
                    ti.subject_to(sw.contact(s, pt)(q_minus, dq_minus, S)[0][1] == 0)
                nxt = self.domains[d + 1]
                Jn = ca.Function('Jn', [sw._q, sw._dq, self._subject], [
                    self._contact_terms(nxt, sw._q, sw._dq)[1]])(q_minus, dq_minus, S)
                lam_s = ti.variable(nxt.n_constraints)          # in units of m x 1 m/s
                lam = mtot * lam_s
                self.impulses.append(lam_s)
                ti.subject_to((sw.mass_matrix(q_minus, S) @ (Bv['dq'][:, 0] - dq_minus)
                               - Jn.T @ lam) / mtot == 0)
                ti.subject_to(Jn @ Bv['dq'][:, 0] == 0)
                for idx in nxt.force_layout().values():
                    for k in idx['z']:
                        ti.subject_to(lam_s[k] >= 0)
            else:
                ti.subject_to(Bv['dq'][:, 0] == dq_minus)
        # periodicity under leg swap, travel, step time
        R = sw.relabel()
        toe.no_energy_injection(ti, [V['q'][:, -1] for V in self.vars], R)
        q0, dq0 = self.vars[0]['q'][:, 0], self.vars[0]['dq'][:, 0]
        qe, dqe = self.vars[-1]['q'][:, -1], self.vars[-1]['dq'][:, -1]
        ti.subject_to((R @ qe)[1:] == q0[1:])
        ti.subject_to(R @ dqe == dq0)
        ti.subject_to(q0[0] == 0)
        travel = sw.com(qe, S)[0] - sw.com(q0, S)[0]
        ti.subject_to(ti.bounded(P[2], travel, P[3]))
        self.step_time = sum(V['T'] for V in self.vars)
        ti.subject_to(ti.bounded(P[4], self.step_time, P[5]))
        self.cost = cost
        ti.minimize(cost + penalty)
        # numeric accessors, evaluated on (x, p)
        outs = []
        for V in self.vars:
            outs += [V['q'], V['dq'], V['ddq'], V['u'], V['f'], V['T'], V['gamma']]
        outs += [mtot * lam for lam in self.impulses]
        self._unpack = ca.Function('unpack', [ti.x, ti.p], outs + [toe.stiffness(), cost, penalty])
        self._bounds = ca.Function('bounds', [ti.p], [ti.lbg, ti.ubg])

    # ------------------------------------------------------------------ solver
    def _structure_key(self) -> tuple:
        o = asdict(self.opt)
        for k in ('min_travel_m', 'max_step_time_s'):     # NLP parameters, not structure
            o.pop(k)
        o['joint_bounds'] = tuple(sorted((k, tuple(v)) for k, v in o['joint_bounds'].items()))
        o['min_domain_times'] = tuple(sorted(o['min_domain_times'].items()))
        return (self.p.model, self._overrides(self.p), tuple(sorted(o.items())))

    def _solver(self, warm: bool):
        """The cached IPOPT solver for this structure (built on first use: a few seconds)."""
        key = (self._structure_key(), warm)
        if key not in _SOLVERS:
            ipopt = {'max_iter': self.opt.max_iter, 'tol': self.opt.tol,
                     'print_level': self.opt.print_level, 'mu_strategy': 'adaptive',
                     'linear_solver': 'mumps', 'sb': 'yes'}
            if self.opt.max_wall_time_s > 0:
                ipopt['max_wall_time'] = float(self.opt.max_wall_time_s)
            if warm:
                # primal-dual start next to a solution: small barrier, no push off the bounds
                ipopt.update({'warm_start_init_point': 'yes', 'mu_init': 1e-6,
                              'warm_start_bound_push': 1e-9,
                              'warm_start_slack_bound_push': 1e-9,
                              'warm_start_mult_bound_push': 1e-9})
            ti = self.opti
            cb = _Progress(ti.nx, ti.ng, ti.np)
            opts = {'print_time': False, 'ipopt': ipopt, 'iteration_callback': cb}
            if self.opt.derivatives == 'casadi':
                # CasADi differentiates the whole SX-expanded NLP (the reference path)
                nlp = {'x': ti.x, 'p': ti.p, 'f': ti.f, 'g': ti.g}
                twin = _SOLVERS.get((key[0], not warm))
                if twin is not None:
                    # the same NLP with other IPOPT options: reuse its derivative functions
                    for name, fn in (('hess_lag', 'nlp_hess_l'), ('jac_g', 'nlp_jac_g'),
                                     ('grad_f', 'nlp_grad_f')):
                        opts[name] = twin[0].get_function(fn)
                solver = ca.nlpsol('toe_step', 'ipopt', nlp, dict(opts, expand=True))
            else:
                fns = self.derivative_functions()
                opts.update(grad_f=fns['grad_f'], jac_g=fns['jac_g'], hess_lag=fns['hess_lag'])
                solver = ca.nlpsol('toe_step', 'ipopt', fns['nlp'], opts)
            _SOLVERS[key] = (solver, cb)
        return _SOLVERS[key][:2]

    def derivative_functions(self) -> dict:
        """nlp (x, p) -> (f, g), grad_f, jac_g, hess_lag for nlpsol (built once per
        structure and process)."""
        key = ('derivatives', self._structure_key())
        if key not in _SOLVERS:
            ti = self.opti
            fresh = ca.Function('fg', [ti.x, ti.p], [ti.f, ti.g])
            cache, entry = SolverCache(), entry_key(self._structure_key())
            fns = cache.load(entry, fresh, self.parameter_values)
            self.derivatives_from = 'disk cache' if fns else 'built'
            if fns is None:
                fns = NlpDerivatives(ti.x, ti.p, ti.f, ti.g, self.blocks).functions()
                cache.store(entry, fns)
            _SOLVERS[key] = fns
        return _SOLVERS[key]

    def prepare(self, warm: bool | None = None) -> float:
        """Build (or fetch) the solver now (default: the kind the current initial guess
        needs, cold or warm); returns the seconds it took."""
        t0 = time.perf_counter()
        self._solver(self._warm if warm is None else warm)
        return time.perf_counter() - t0

    # ------------------------------------------------------------------ guesses
    def _initial_x(self) -> np.ndarray:
        return np.array(self.opti.debug.value(self.opti.x, self.opti.initial())).ravel()

    def interpolation_guess(self, step_length: float = 0.6, step_time: float = 0.5):
        """Generic guess: straight-line interpolation between a double-support-like start
        pose and its leg-swapped, shifted copy; durations split evenly."""
        self._warm, self._lam0 = False, None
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
            self.opti.set_initial(V['gamma'], 0)
            normal = [k for idx in self.domains[d].force_layout().values() for k in idx['z']]
            f0 = np.zeros(self.domains[d].n_constraints)
            f0[normal] = 1.0 / max(1, len(normal))          # weight shared evenly [m g]
            self.opti.set_initial(V['f_s'], np.repeat(f0[:, None], M, 1))
            self.opti.set_initial(V['T'], T)
        for lam in self.impulses:
            self.opti.set_initial(lam, 0)
        self._x0 = self._initial_x()

    def warm_start(self, traj: Trajectory, source: Anthropometry | None = None,
                   dual: bool = True):
        """Initial guess from an earlier solution of the same model.

        On the same mesh the whole decision vector and the constraint multipliers are reused
        (a primal-dual warm start). If the subject differs from ``source`` (the subject
        ``traj`` was solved for) or the mesh differs, the trajectory is resampled onto this
        mesh in normalised time and scaled to this subject: lengths with height, time and
        velocities with sqrt(height) (dynamic similarity); forces and torques are already
        stored per body weight. ``dual=False``: the primal guess only, with the cold solver
        (for a start far from this problem's optimum, e.g. a different toe spring).
        """
        src = source or self.p
        same_mesh = traj.x is not None and traj.x.size == self.opti.nx
        self._warm = same_mesh and dual
        self._lam0 = traj.lam_g if same_mesh and traj.lam_g is not None \
            and traj.lam_g.size == self.opti.ng else None
        if same_mesh and (src.height_m, src.mass_kg) == (self.p.height_m, self.p.mass_kg):
            self._x0 = np.array(traj.x, float)
            return
        if same_mesh:
            self.opti.set_initial(self.opti.x, traj.x)       # impulses, gamma as they were
        lr = self.p.height_m / src.height_m
        tr = np.sqrt(lr)
        src_mg = src.total_mass * G
        M = self.opt.nodes_per_domain
        pos = np.ones(self.walker.nq)
        pos[:2] = lr                                     # base x, z are lengths; rest angles
        for d, V in enumerate(self.vars):
            s_old = np.linspace(0, 1, traj.q[d].shape[1])
            s_new = np.linspace(0, 1, M)
            res = lambda a: np.array([np.interp(s_new, s_old, row) for row in a])  # noqa: E731
            self.opti.set_initial(V['q'], res(traj.q[d]) * pos[:, None])
            self.opti.set_initial(V['dq'], res(traj.dq[d]) * (pos / tr)[:, None])
            self.opti.set_initial(V['ddq'], res(traj.ddq[d]) * (pos / lr)[:, None])
            self.opti.set_initial(V['u_s'], res(traj.u[d]) / (0.1 * src_mg))
            self.opti.set_initial(V['f_s'], res(traj.f[d]) / src_mg)
            self.opti.set_initial(V['T'], traj.durations[d] * tr)
        if self.toe.spring:
            # k [N m/rad] scales with m g L; one value per k variable (mean if counts differ);
            # from an actuated toe: the least-squares spring of its torque on its angle
            k = traj.stiffness
            if k is None or not len(k):
                rows = list(self.toe.rows.values())
                th = np.concatenate([q[[r + 3 for r in rows]].ravel() for q in traj.q])
                tau = np.concatenate([u[rows].ravel() for u in traj.u])
                k = [max(0.0, -float(th @ tau) / max(float(th @ th), 1e-12))]
            k = np.asarray(k, float) * (self.u_scale / (0.1 * src_mg)) * lr
            n = self.toe.k_s.shape[0]
            self.opti.set_initial(self.toe.k_s, (k if k.size == n else np.full(n, k.mean()))
                                  / self.u_scale)
        self._x0 = self._initial_x()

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
        impulses = [o.ravel() for o in out[7 * nd:-3]]
        durations = np.array([float(np.ravel(p[5])[0]) for p in per])
        M = self.opt.nodes_per_domain
        t_start = np.concatenate([[0], np.cumsum(durations)[:-1]])
        traj = Trajectory(
            t=[ts + np.linspace(0, T, M) for ts, T in zip(t_start, durations)],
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
            'max_constraint_violation': viol,
        }
