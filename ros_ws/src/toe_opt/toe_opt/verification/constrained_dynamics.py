"""The walker's constrained dynamics, numerically, for verification: accelerations and contact
forces of a domain, forward simulation knot to knot, the fastest unstable mode. Code the NLP
never sees (no defects, no corrections). Units: SI; q'' [rad/s^2 | m/s^2], forces [N]."""
from __future__ import annotations

import json
import math
import threading

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from ..collocation.hermite_simpson import quadratic
from ..model.gait_domains import Domain
from ..model.walker import Walker


class DomainDynamics:
    """Numeric M, h, stacked contact rows (phi, J, J'q') of one domain, one CasADi evaluation
    with one dense output, through the Function's buffer: numpy arrays bound once (per
    thread), so an evaluation costs no conversion (29 us instead of 118 us for the 9-link
    first domain: the conversions were most of a forward simulation)."""

    def __init__(self, walker: Walker, dom: Domain):
        q, dq = ca.SX.sym('q', walker.nq), ca.SX.sym('dq', walker.nq)
        phis, Js, jds = [], [], []
        for side, point, axis in dom.force_rows:
            phi, J, jd = walker.contact(side, point)(q, dq)
            r = 0 if axis == 'x' else 1
            phis.append(phi[r]); Js.append(J[r, :]); jds.append(jd[r])
        self.nc = nc = len(phis)
        n = walker.nq
        parts = [ca.vec(walker.mass_matrix(q)), walker.bias(q, dq), ca.vertcat(*phis),
                 ca.vec(ca.vertcat(*Js)) if nc else ca.SX(0, 1), ca.vertcat(*jds)]
        # common subexpressions removed: 9314 -> 3903 instructions (9-link, first domain)
        self.f = ca.Function('dyn', [q, dq], [ca.cse(ca.densify(ca.vertcat(*parts)))])
        self._cuts = np.cumsum([n * n, n, nc, nc * n])
        self.n = n
        self.B = np.asarray(walker.B, float)
        self._local = threading.local()

    def _evaluate(self, q, dq) -> np.ndarray:
        b = self._local
        if not hasattr(b, 'run'):
            b.q, b.dq = np.zeros(self.n), np.zeros(self.n)
            b.out = np.zeros(self.f.nnz_out(0))
            b.buf, b.run = self.f.buffer()
            b.buf.set_arg(0, memoryview(b.q))
            b.buf.set_arg(1, memoryview(b.dq))
            b.buf.set_res(0, memoryview(b.out))
        b.q[:], b.dq[:] = q, dq
        b.run()
        return b.out.copy()

    def rows(self, q, dq):
        n, nc = self.n, self.nc
        flat = self._evaluate(q, dq)
        a, b, c, d = self._cuts
        M, h, phi, J, jd = flat[:a], flat[a:b], flat[b:c], flat[c:d], flat[d:]
        return (M.reshape(n, n, order='F'), h, phi, J.reshape(nc, n, order='F'), jd)

    def accel(self, q, dq, u):
        """(q'', F) of the constrained dynamics [rad/s^2 | m/s^2, N]."""
        M, h, _, J, jd = self.rows(q, dq)
        n = self.n
        K = np.zeros((n + self.nc, n + self.nc))       # per call: shared across threads
        K[:n, :n], K[:n, n:], K[n:, :n] = M, -J.T, J
        rhs = np.concatenate([self.B @ u - h, -jd])
        sol = np.linalg.solve(K, rhs)
        return sol[:n], sol[n:]


_BUILT: dict = {}
_KEEP = 32                   # domain dynamics kept per process (a few subjects' worth)


def domain_dynamics(walker: Walker, dom: Domain) -> DomainDynamics:
    """:class:`DomainDynamics` of ``dom`` for ``walker``'s body, built once per process and
    body (a spring curve verifies some 35 solutions of one subject)."""
    key = (json.dumps(walker.p.to_dict(), sort_keys=True, default=str), dom.name,
           tuple(dom.force_rows))
    dd = _BUILT.get(key)
    if dd is None:
        if len(_BUILT) >= _KEEP:
            _BUILT.pop(next(iter(_BUILT)))
        dd = _BUILT[key] = DomainDynamics(walker, dom)
    return dd


def quadratic_at(ya, ym, yb, s):
    """:func:`hermite_simpson.quadratic` at every s (one column per s)."""
    s = np.atleast_1d(np.asarray(s, float))[None, :]
    ya, ym, yb = (np.asarray(y, float)[:, None] for y in (ya, ym, yb))
    return quadratic(ya, ym, yb, s)


def _interval(dd, u, h, k, y0):
    """The state [q; q'] at knot ``k + 1`` integrated from ``y0`` at knot ``k``, torques
    quadratic through the interval's knot, midpoint, knot; None if the integration fails.
    One interval per call: the torques' slope jumps at the knots, which a high-order
    method crossing them pays for in hundreds of tiny steps."""
    n = dd.n
    ua, um, ub = u[:, 2 * k], u[:, 2 * k + 1], u[:, 2 * k + 2]

    def rhs(t, y):
        return np.concatenate([y[n:], dd.accel(y[:n], y[n:], quadratic(ua, um, ub, t / h))[0]])

    try:
        ivp = solve_ivp(rhs, (0.0, h), y0, method='DOP853', rtol=1e-10, atol=1e-10)
    except np.linalg.LinAlgError:
        return None
    return ivp.y[:, -1] if ivp.success and np.all(np.isfinite(ivp.y[:, -1])) else None


def forward_simulation(dd, u, h, K, q, dq):
    """Forward simulations of one domain with the torques as Hermite-Simpson assumes:
    ``(ends, open_end)``, where ``ends[k]`` is the state [q; q'] reached at knot ``k + 1``
    from knot ``k``'s state, and ``open_end`` the state at the domain's end reached open
    loop from its start, interval after interval (its first interval is ``ends[0]``, not
    integrated twice). None where an integration failed."""
    ends = [_interval(dd, u, h, k, np.concatenate([q[:, 2 * k], dq[:, 2 * k]]))
            for k in range(K)]
    y = ends[0]
    for i in range(1, K):
        if y is None:
            break
        y = _interval(dd, u, h, i, y)
    return ends, y


def com_gap(w, com, vcom, y, q, dq, b):
    """COM (position, velocity) gap [m, m/s] between a simulated state ``y`` = [q; q'] and
    point ``b`` of the solution; inf for a failed simulation (None)."""
    if y is None:
        return math.inf, math.inf
    n = w.nq
    return (float(np.linalg.norm(com(y[:n]) - com(q[:, b]))),
            float(np.linalg.norm(vcom(y[:n], y[n:]) - vcom(q[:, b], dq[:, b]))))


def unstable_rate(w, dd, q, dq, u) -> float:
    """Largest real part [1/s] of the eigenvalues of the constrained dynamics linearised at
    (q, q') with the torques held: how fast an open-loop error grows."""
    n = w.nq
    y0 = np.concatenate([q, dq])
    f = lambda y: np.concatenate([y[n:], dd.accel(y[:n], y[n:], u)[0]])  # noqa: E731
    A = np.zeros((2 * n, 2 * n))
    eps = 1e-6
    for i in range(2 * n):
        e = np.zeros(2 * n)
        e[i] = eps
        A[:, i] = (f(y0 + e) - f(y0 - e)) / (2 * eps)
    return float(np.max(np.linalg.eigvals(A).real))
