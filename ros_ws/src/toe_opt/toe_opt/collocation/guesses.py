"""Initial guesses of the step NLP: the generic interpolation guess and warm starts from an
earlier solution (same mesh: primal-dual; otherwise resampled and scaled to the subject)."""
from __future__ import annotations

import numpy as np

from ..model.anthropometry import G, Anthropometry
from ..model.gait_domains import domains_for, sequence_named
from .hermite_simpson import resample
from .options import Trajectory


DUAL_HEIGHT_CHANGE = 0.10       # relative height change up to which duals are reused


def domain_ends_from(src_ends, src_counts, counts) -> list[float]:
    """End times [s] of this sequence's domains from another sequence's (``src_ends``),
    each domain closed by ``counts[d]`` events at one instant (the source's by
    ``src_counts``): the k-th event takes the time of the k-th earliest source event, a
    domain of several events ends at the mean of theirs. Without the same number of events,
    the source's ends in time order."""
    times = np.sort(np.repeat(np.asarray(src_ends, float), src_counts))
    if len(times) != sum(counts):
        return [float(e) for e in np.sort(src_ends)][:len(counts)]
    cuts = np.cumsum(counts)
    return [float(np.mean(times[a:b])) for a, b in zip(np.r_[0, cuts[:-1]], cuts)]


class GuessMixin:
    """Guesses for :class:`~toe_opt.collocation.transcription.StepProblem` (which it is mixed
    into): they set ``_x0`` (the primal start), ``_warm`` and ``_lam0`` (dual start)."""

    def _initial_x(self) -> np.ndarray:
        if self.travel_var is not None:      # the travel scalar follows the guessed motion
            self.opti.set_value(self._P, self._parameters())
            L = float(self.opti.debug.value(self.travel_expr, self.opti.initial()
                                            + self.opti.value_parameters()))
            self.opti.set_initial(self.travel_var, max(L, 0.1))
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
        for d, V in enumerate(self.vars):
            M = self.points[d]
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
                   dual: bool = True, nearby: bool = False):
        """Initial guess from an earlier solution of the same model.

        On the same mesh the whole decision vector and the constraint multipliers are reused
        (a primal-dual warm start). If the subject differs from ``source`` (the subject
        ``traj`` was solved for) or the mesh differs, the trajectory is resampled onto this
        mesh in normalised time and scaled to this subject: lengths with height, time and
        velocities with sqrt(height) (dynamic similarity); forces and torques are already
        stored per body weight. ``dual=False``: the primal guess only, with the cold solver
        (for a start far from this problem's optimum, e.g. a different toe spring).
        ``nearby=True``: without a dual warm start, the 'primal' solver (small initial
        barrier): for a solution of a nearby problem (another speed, spring or objective).
        """
        src = source or self.p
        same_mesh = traj.x is not None and traj.x.size == self.opti.nx
        # multipliers of a much taller or shorter body mislead IPOPT: from the 1.83 m
        # reference a primal-dual start took 302 iterations to 1.62 m, the primal one 58
        # (24 vs 66 to 1.70 m, so the dual start is kept within DUAL_HEIGHT_CHANGE)
        near = abs(self.p.height_m / src.height_m - 1.0) <= DUAL_HEIGHT_CHANGE
        self._lam0 = traj.lam_g if same_mesh and traj.lam_g is not None \
            and traj.lam_g.size == self.opti.ng else None
        # a warm (small-barrier) start needs the multipliers of the same NLP
        self._warm = same_mesh and dual and near and self._lam0 is not None
        if nearby and not self._warm:
            self._warm = 'primal'
        if same_mesh and (src.height_m, src.mass_kg) == (self.p.height_m, self.p.mass_kg):
            self._x0 = np.array(traj.x, float)
            return
        if same_mesh:
            self.opti.set_initial(self.opti.x, traj.x)       # impulses, gamma as they were
        lr = self.p.height_m / src.height_m
        tr = np.sqrt(lr)
        src_mg = src.total_mass * G
        pos = np.ones(self.walker.nq)
        pos[:2] = lr                                     # base x, z are lengths; rest angles
        a_lim = np.r_[[self.opt.max_base_accel_m_s2] * 2,
                      [self.opt.max_joint_accel_rad_s2] * (self.walker.nq - 2)][:, None]
        # onto a finer mesh (no domain loses points): along the source's interpolant; onto a
        # coarser one, by straight lines in normalised time (on the tests' 11 -> 7-point
        # speed-matched start the interpolant took IPOPT 356 s instead of 93 iterations)
        finer = not same_mesh and all(M >= q.shape[1] for M, q in zip(self.points, traj.q))
        for d, V in enumerate(self.vars):
            M = self.points[d]
            if traj.q[d].shape[1] == M or not finer:
                s_old, s_new = np.linspace(0, 1, traj.q[d].shape[1]), np.linspace(0, 1, M)
                q, dq, ddq, u, f = (np.array([np.interp(s_new, s_old, row) for row in a])
                                    for a in (traj.q[d], traj.dq[d], traj.ddq[d], traj.u[d],
                                              traj.f[d]))
                ddq = ddq * (pos / lr)[:, None]
            else:
                # another mesh: along the source's own interpolant, within the mesh's
                # acceleration bounds (between two points on a bound the quadratic bulges
                # past it: the shipped reference on 21 points started 75 rad/s^2 outside)
                q, dq, ddq, (u, f) = resample(traj.q[d], traj.dq[d], traj.ddq[d],
                                              (traj.u[d], traj.f[d]), M, traj.durations[d])
                ddq = np.clip(ddq * (pos / lr)[:, None], -a_lim, a_lim)
                self.opti.set_initial(V['gamma'], 0)
            self.opti.set_initial(V['q'], q * pos[:, None])
            self.opti.set_initial(V['dq'], dq * (pos / tr)[:, None])
            self.opti.set_initial(V['ddq'], ddq)
            self.opti.set_initial(V['u_s'], u / (0.1 * src_mg))
            self.opti.set_initial(V['f_s'], f / src_mg)
            self.opti.set_initial(V['T'], traj.durations[d] * tr)
        if finer and traj.impulses is not None \
                and len(traj.impulses) == len(self.impulses):
            # impacts do not depend on the mesh: each impulse [N s] per kg, in this body's
            # time scale (a velocity jump scales with sqrt(height))
            for lam, imp in zip(self.impulses, traj.impulses):
                if np.size(imp) == lam.shape[0]:
                    self.opti.set_initial(lam, np.asarray(imp, float) / src.total_mass * tr)
        self._spring_guess(traj, src, lr)
        self._x0 = self._initial_x()

    def _spring_guess(self, traj: Trajectory, src: Anthropometry, lr: float) -> None:
        src_mg = src.total_mass * G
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

    def resequenced_guess(self, traj: Trajectory, domain_names, source: Anthropometry):
        """Primal guess from a solution walked in another contact sequence (the 'primal'
        solver: small initial barrier, no multipliers).

        The source step is resampled in time; this sequence's events take the source's
        event times in their own order (the k-th event at the k-th earliest source event;
        a domain closed by events at one instant ends at the mean of theirs), so the motion
        is kept and only the domain boundaries move. Contact forces are taken where
        the source domain at that instant holds the same point, else zero; impulses zero.
        Lengths, times and velocities are scaled to this subject as in :meth:`warm_start`.
        """
        self._warm, self._lam0 = 'primal', None
        src = source
        lr = self.p.height_m / src.height_m
        tr = np.sqrt(lr)
        src_mg = src.total_mass * G
        seq = sequence_named(src.model, domain_names)
        # the source's contact rows: a locked-toe step holds other points than a spring's
        src_doms = next((doms for doms in (domains_for(src.model, seq, locked)
                                           for locked in (False, True))
                         if [d.n_constraints for d in doms] == [f.shape[0] for f in traj.f]),
                        domains_for(src.model, seq))
        ends = np.cumsum(traj.durations)
        mine = domain_ends_from(ends, [len(d.events) for d in src_doms],
                                [len(d.events) for d in self.domains])
        t_all = np.concatenate(traj.t)
        order = np.argsort(t_all, kind='stable')
        t_all = t_all[order]
        cat = {k: np.concatenate(getattr(traj, k), axis=1)[:, order]
               for k in ('q', 'dq', 'ddq', 'u')}
        bounds = np.concatenate([[0.0], mine])
        pos = np.ones(self.walker.nq)
        pos[:2] = lr
        for d, (V, dom) in enumerate(zip(self.vars, self.domains)):
            M = self.points[d]
            t = np.linspace(bounds[d], bounds[d + 1], M)
            res = lambda a: np.array([np.interp(t, t_all, row) for row in a])  # noqa: E731
            self.opti.set_initial(V['q'], res(cat['q']) * pos[:, None])
            self.opti.set_initial(V['dq'], res(cat['dq']) * (pos / tr)[:, None])
            self.opti.set_initial(V['ddq'], res(cat['ddq']) * (pos / lr)[:, None])
            self.opti.set_initial(V['u_s'], res(cat['u']) / (0.1 * src_mg))
            f = np.zeros((dom.n_constraints, M))
            for j, tj in enumerate(t):
                k = min(int(np.searchsorted(ends, tj, side='left')), len(src_doms) - 1)
                rows = src_doms[k].force_rows
                tk = traj.t[k]
                for r, row in enumerate(dom.force_rows):
                    if row in rows:
                        f[r, j] = np.interp(tj, tk, traj.f[k][rows.index(row)]) / src_mg
            self.opti.set_initial(V['f_s'], f)
            self.opti.set_initial(V['T'], max(bounds[d + 1] - bounds[d], 0.05) * tr)
            self.opti.set_initial(V['gamma'], 0)
        for lam in self.impulses:
            self.opti.set_initial(lam, 0)
        self._spring_guess(traj, src, lr)
        self._x0 = self._initial_x()
