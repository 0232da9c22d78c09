"""The events between a step's domains (paper Eq. 9): continuity of the configuration, and at a
contact-creating event the new contact points on the ground and the rigid impact map.

At an impact the post-impact velocity satisfies ``M (q'+ - q'-) = J^T Lambda`` and
``J q'+ = 0`` for the next domain's held contacts, with the normal impulses ``Lambda_n >= 0``.
Impulses are decision variables in units of body mass x 1 m/s (N s / (m_total 1 m/s)).
"""
from __future__ import annotations

import casadi as ca

from ..model.gait_domains import Domain
from .mesh_functions import contact_terms


def link_domains(ti: ca.Opti, sw, subject: ca.SX, S, domains: tuple[Domain, ...],
                 vars_: list[dict], mtot) -> list:
    """Constrain every domain's first point to the previous domain's last (``vars_``: each
    domain's decision variables, ``S`` the subject parameters, ``mtot`` the body mass [kg]
    as an expression). Returns the scaled impulse variables, one per impact, in order."""
    impulses = []
    for d, dom in enumerate(domains[:-1]):
        A, Bv = vars_[d], vars_[d + 1]
        q_minus, dq_minus = A['q'][:, -1], A['dq'][:, -1]
        ti.subject_to(Bv['q'][:, 0] == q_minus)
        if not dom.impact:
            ti.subject_to(Bv['dq'][:, 0] == dq_minus)
            continue
        for s, pt in dom.new_contacts:
            ti.subject_to(sw.contact(s, pt)(q_minus, dq_minus, S)[0][1] == 0)
        nxt = domains[d + 1]
        Jn = ca.Function('Jn', [sw._q, sw._dq, subject], [
            contact_terms(sw, subject, nxt, sw._q, sw._dq)[1]])(q_minus, dq_minus, S)
        lam_s = ti.variable(nxt.n_constraints)
        impulses.append(lam_s)
        ti.subject_to((sw.mass_matrix(q_minus, S) @ (Bv['dq'][:, 0] - dq_minus)
                       - Jn.T @ (mtot * lam_s)) / mtot == 0)
        ti.subject_to(Jn @ Bv['dq'][:, 0] == 0)
        for idx in nxt.force_layout().values():
            for k in idx['z']:
                ti.subject_to(lam_s[k] >= 0)
    return impulses
