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
  swinging foot clears the floor by ``swing_clearance_m`` (1 cm; :mod:`.swing_clearance`:
  at the first domain's points from its third on, or on a parabola over the swing's time);
  without that the optimum scuffed the toe back onto the floor after toe-off and glided the
  heel along it before heel strike, which no foot can do without tripping.
- **Checked, not assumed**: :mod:`toe_opt.verification.verify` re-simulates every interval and checks
  momentum, energy and contacts between the points; a solution counts only if it passes.

The subject's height and mass are NLP *parameters*: one IPOPT solver is built per model, mesh
and options and reused for every subject. Its derivatives are assembled from the derivatives
of the per-point and per-interval Functions (:mod:`.nlp_derivatives`, a few seconds) and kept
on disk (:mod:`.solver_cache`); :mod:`.ipopt_solver` builds and caches the solvers, and
:mod:`.step_solve` runs them. Forces and torques are optimised in units of body
weight so that every decision variable is O(1).
"""
from __future__ import annotations

from dataclasses import asdict

import casadi as ca
import numpy as np

from ..model.anthropometry import G, Anthropometry
from ..model.gait_domains import Domain, domains_for
from ..model.toe_models import ToeJoint, toe_locked
from ..model.walker import Walker
from .guesses import GuessMixin
from .effort import effort_integrand, work_integrand
from .excitation import continuity_rows, rate_effort
from .hermite_simpson import quadratic, simpson_weights
from .domain_events import link_domains
from .mesh_functions import interval_function, point_function, weight
from .nlp_derivatives import Block
from .swing_clearance import check_rule, envelope_rows, points_heights
from .nlp_parameters import ParameterMixin
from .step_solve import SolveMixin
from .options import SolveOptions, Trajectory, domain_point_counts

__all__ = ['SolveOptions', 'StepProblem', 'Trajectory']

N_GAIT_PARAMS = 7           # NLP parameters before the toe model's (parameter_values)
# the objective: effort (paper Eq. 5-6: sum u^2 dt / m g; or sum |u| dt / m g, and the torque
# rate: SolveOptions.effort_norm, torque_rate_time_s) per step, per metre of COM travel,
# or per metre with the muscles' positive joint work (/ m g, smoothed; negative work counted at
# SolveOptions.negative_work_ratio) added at SolveOptions.work_weight
OBJECTIVES = ('effort', 'effort-per-distance', 'effort+work-per-distance')


class StepProblem(GuessMixin, ParameterMixin, SolveMixin):
    """The NLP of one periodic step for one walker model; the subject is a parameter."""

    def __init__(self, params: Anthropometry, options: SolveOptions | None = None):
        self.opt = options or SolveOptions()
        if self.opt.nodes_per_domain < 3 or self.opt.nodes_per_domain % 2 == 0:
            raise ValueError('nodes_per_domain must be odd and >= 3')
        self.locked = toe_locked(asdict(self.opt))
        self.domains: tuple[Domain, ...] = domains_for(params.model, self.opt.sequence,
                                                       self.locked)
        self.points = domain_point_counts(self.opt, len(self.domains))   # per domain
        self._subject = ca.SX.sym('subject', 2)            # [height m, mass kg]
        self._template = params
        self.sym_walker = Walker(params.symbolic(self._subject[0], self._subject[1]),
                                 self._subject)
        self.set_subject(params)
        self._x0 = None
        self.travel_var = self.travel_expr = None
        self._lam0 = None
        self.derivatives_from = 'not built'     # then 'built', 'disk cache' or 'process'
        self._warm = False
        self.fix_gait()
        self.fix_stiffness()
        self._build()

    # ------------------------------------------------------------------ NLP
    def _build(self):
        sw, opt = self.sym_walker, self.opt
        nq, nu = sw.nq, sw.nu
        ti = ca.Opti()
        self.opti = ti
        # [height, mass, travel lo, hi, step time lo, hi, speed, toe model's]
        P = ti.parameter(N_GAIT_PARAMS + ToeJoint.N_PARAMS)
        S = P[0:2]
        self._P = P
        self._S = S
        mg = ca.Function('mg', [self._subject], [weight(self.sym_walker)])(S)
        self.toe = toe = ToeJoint(opt.toe, sw.coord_names, len(self.domains), ti, P[N_GAIT_PARAMS:], mg)
        charged = toe.charged(nu)
        cost, penalty, work = 0, 0, ca.MX(0)
        check_rule(opt.swing_clearance_rule)
        if opt.objective not in OBJECTIVES:
            raise ValueError(f'objective {opt.objective!r}: one of {", ".join(OBJECTIVES)}')
        with_work = opt.objective == 'effort+work-per-distance'
        self.vars = []
        self.blocks: list[Block] = []       # mapped point / interval calls (nlp_derivatives)
        names = sw.coord_names
        for d, dom in enumerate(self.domains):
            nc, M = dom.n_constraints, self.points[d]
            K = (M - 1) // 2
            weights = ca.DM(simpson_weights(M)).T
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
            fn = point_function(sw, self._subject, opt, dom)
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
            if d == 0 and opt.swing_clearance_m > 0 and opt.swing_clearance_rule == 'points':
                for z in points_heights(sw, dom, V, S, M):
                    ti.subject_to(z >= opt.swing_clearance_m)
            ti.subject_to(ti.bounded(-opt.torque_limit_nm, ca.vec(V['u']), opt.torque_limit_nm))
            for i, n in enumerate(names[2:], start=2):
                key = n.split('_', 1)[-1]
                if key in opt.joint_bounds:
                    lo, hi = opt.joint_bounds[key]
                    ti.subject_to(ti.bounded(lo, V['q'][i, :].T, hi))
                if self.locked and key == 'mtp':
                    # held at angle, rate and acceleration: held at the angle alone, the
                    # toe swung between the points (the cubic through zeros with non-zero
                    # slopes, on the acceleration bound) and its free holding torque did work
                    ti.subject_to(V['q'][i, :].T == 0)
                    ti.subject_to(V['dq'][i, 0] == 0)
                    ti.subject_to(V['ddq'][i, 0] == 0)
            toe.constrain(ti, d, V['u_s'], V['q'], V['dq'], opt.toe_damping_nm_s_per_rad)
            u_charged = V['u'][charged, :]
            cost += dt * ca.sum2(effort_integrand(u_charged, opt.effort_norm) * weights) / mg
            if opt.torque_rate_time_s > 0:
                cost += opt.torque_rate_time_s ** 2 * rate_effort(u_charged, dt) / mg
            if with_work:
                # the muscles' work only: a spring's (or a held toe's) torque is not charged
                power = V['u_s'][charged, :] * V['dq'][[3 + r for r in charged], :]
                spent = work_integrand(power, opt.negative_work_ratio)
                work += 0.1 * dt * ca.sum2(spent * weights)     # / m g [m]
            a_lim = np.r_[[opt.max_base_accel_m_s2] * 2, [opt.max_joint_accel_rad_s2] * (nq - 2)]
            ti.subject_to(ti.bounded(-ca.repmat(a_lim, 1, M), V['ddq'], ca.repmat(a_lim, 1, M)))
            g_lim = np.r_[[opt.gamma_limit_m] * nc, [opt.gamma_limit_m_s] * nc,
                          [opt.gamma_limit_m] * nc, [opt.gamma_limit_m_s] * nc]
            ti.subject_to(ti.bounded(-ca.repmat(g_lim, 1, K), V['gamma'], ca.repmat(g_lim, 1, K)))
            penalty += opt.gamma_weight * ca.sumsqr(V['gamma'])
            args = [V['q'][:, 0:-1:2], V['dq'][:, 0:-1:2], V['ddq'][:, 0:-1:2],
                    V['q'][:, 1::2], V['dq'][:, 1::2], V['ddq'][:, 1::2],
                    V['q'][:, 2::2], V['dq'][:, 2::2], V['ddq'][:, 2::2], V['gamma'], dt, S]
            fn = interval_function(sw, self._subject, dom)
            e, clear = outs = fn.map(K)(*args)
            self.blocks.append(Block(fn, K, args, list(outs)))
            ti.subject_to(ca.vec(e) == 0)
            if clear.shape[0]:
                ti.subject_to(ca.vec(clear) >= 0)
        if opt.swing_clearance_m > 0 and opt.swing_clearance_rule == 'envelope':
            for row in envelope_rows(sw, self.domains, self.vars, S, opt.swing_clearance_m,
                                     self.points):
                ti.subject_to(row >= 0)
        # events between domains: continuity, impact maps
        mtot = mg / G
        self.impulses = link_domains(ti, sw, self._subject, S, self.domains, self.vars, mtot)
        # periodicity under leg swap, travel, step time
        R = sw.relabel()
        toe.no_energy_injection(ti, [V['q'][:, -1] for V in self.vars], R)
        if opt.torque_rate_time_s > 0:
            for row in continuity_rows([V['u_s'][:, 0] for V in self.vars],
                                       [V['u_s'][:, -1] for V in self.vars], R[3:, 3:], charged):
                ti.subject_to(row == 0)
        q0, dq0 = self.vars[0]['q'][:, 0], self.vars[0]['dq'][:, 0]
        qe, dqe = self.vars[-1]['q'][:, -1], self.vars[-1]['dq'][:, -1]
        ti.subject_to((R @ qe)[1:] == q0[1:])
        ti.subject_to(R @ dqe == dq0)
        ti.subject_to(q0[0] == 0)
        travel = sw.com(qe, S)[0] - sw.com(q0, S)[0]
        ti.subject_to(ti.bounded(P[2], travel, P[3]))
        self.step_time = sum(V['T'] for V in self.vars)
        ti.subject_to(ti.bounded(P[4], self.step_time, P[5]))
        if opt.max_double_support_s > 0:
            ti.subject_to(sum(V['T'] for V, dom in zip(self.vars, self.domains)
                              if dom.double_support) <= opt.max_double_support_s)
        if opt.speed_matched:
            ti.subject_to(travel - P[6] * self.step_time == 0)
        if opt.objective != 'effort':
            # one scalar for the travel, so that dividing by it couples every torque with
            # one variable, not with the 2 nq coordinates the travel is made of
            L = ti.variable()
            self.travel_var, self.travel_expr = L, travel
            ti.subject_to(L == travel)
            ti.subject_to(L >= 0.05)
            cost = (cost + opt.work_weight * work) / L
        self.cost = cost
        ti.minimize(cost + penalty)
        # numeric accessors, evaluated on (x, p)
        outs = []
        for V in self.vars:
            outs += [V['q'], V['dq'], V['ddq'], V['u'], V['f'], V['T'], V['gamma']]
        outs += [mtot * lam for lam in self.impulses]
        self._unpack = ca.Function('unpack', [ti.x, ti.p],
                                   outs + [work, toe.stiffness(), cost, penalty])
        self._bounds = ca.Function('bounds', [ti.p], [ti.lbg, ti.ubg])
