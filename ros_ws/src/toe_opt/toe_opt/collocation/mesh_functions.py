"""The small CasADi Functions the step NLP repeats over its mesh: one collocation point and
one Hermite-Simpson interval of a gait domain (SX, symbolic in the subject [height, mass]).

Every NLP block (:mod:`toe_opt.collocation.nlp_derivatives`) is one of these mapped over the
domain's points or intervals.
"""
from __future__ import annotations

import casadi as ca

from ..model.anthropometry import G
from ..model.gait_domains import Domain
from ..model.walker import CONTACT_POINTS, SIDES, Walker
from .hermite_simpson import defects, interpolate
from .options import SolveOptions


def _ident(domain_name: str) -> str:
    """A CasADi Function name for a domain: events at one instant ('RHO+LHS') as 'RHO_and_LHS'."""
    return domain_name.replace('+', '_and_')


def contact_terms(w: Walker, subject: ca.SX, dom: Domain, q, dq):
    """Stacked constraint rows: (phi, J, Jdot dq) for the domain's active axes (SX, with
    the symbolic walker)."""
    phis, Js, jds = [], [], []
    for c in dom.contacts:
        phi, J, jd = w.contact(c.side, c.point)(q, dq, subject)
        rows = [0, 1] if c.axes == 'xz' else [1]
        for r in rows:
            phis.append(phi[r]); Js.append(J[r, :]); jds.append(jd[r])
    return ca.vertcat(*phis), ca.vertcat(*Js), ca.vertcat(*jds)


def weight(w: Walker):
    """Symbolic m g [N] of the walker (SX of the subject)."""
    return w.p.total_mass * G


def point_function(w: Walker, s: ca.SX, opt: SolveOptions, dom: Domain) -> ca.Function:
    """One collocation point of a domain, in scaled variables (u_s, f_s).

    Outputs: dynamics residual (Eq. 7, in units of m g), acceleration-level contact
    residual, contact positions phi, contact velocities, and expressions that must be
    >= 0 (unilateral normal forces, friction cone, swing-point non-penetration).
    Contacts are held at every point at all three levels: acceleration fixes the forces
    (index-1 dynamics), velocity and position keep the mesh from drifting.
    """
    q, dq, ddq = (ca.SX.sym(n, w.nq) for n in ('q', 'dq', 'ddq'))
    us, fs = ca.SX.sym('u', w.nu), ca.SX.sym('f', dom.n_constraints)
    mg = weight(w)
    u, f = 0.1 * mg * us, mg * fs
    phi, J, jd = contact_terms(w, s, dom, q, dq)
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
    return ca.Function(f'point_{_ident(dom.name)}', [q, dq, ddq, us, fs, s],
                       [dyn, J @ ddq + jd, phi, J @ dq, ca.vertcat(*ineq)])


def interval_function(w: Walker, subject: ca.SX, dom: Domain) -> ca.Function:
    """Hermite-Simpson defects of one interval with manifold corrections.

    The cubic cannot follow a curved contact manifold exactly, so each defect gets a
    correction J^T gamma normal to the manifold at the point it defines (rows of gamma:
    q interpolation, q' interpolation, q Simpson, q' Simpson; projected collocation, cf.
    Posa, Kuindersma & Tedrake 2016). With contacts held at every point the system stays
    square and gamma is the local integration error.
    """
    nc = dom.n_constraints
    names = ('qa', 'va', 'aa', 'qm', 'vm', 'am', 'qb', 'vb', 'ab')
    sym = {k: ca.SX.sym(k, w.nq) for k in names}
    gam, dt = ca.SX.sym('gamma', 4 * nc), ca.SX.sym('dt')
    X = [ca.vertcat(sym['q' + p], sym['v' + p]) for p in 'amb']
    F = [ca.vertcat(sym['v' + p], sym['a' + p]) for p in 'amb']
    e1, e2 = defects(X[0], X[1], X[2], F[0], F[1], F[2], dt)
    Jm = contact_terms(w, subject, dom, sym['qm'], sym['vm'])[1].T
    Jb = contact_terms(w, subject, dom, sym['qb'], sym['vb'])[1].T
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
    return ca.Function(f'interval_{_ident(dom.name)}', [sym[k] for k in names] + [gam, dt, subject],
                       [res, ca.vertcat(*clear)])
