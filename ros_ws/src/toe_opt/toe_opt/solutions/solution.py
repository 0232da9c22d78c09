"""A solved step as a saveable result: JSON summary + arrays in an .npz beside it."""
from __future__ import annotations

import json
import math
import os
import zipfile
from dataclasses import asdict, dataclass, field

import numpy as np

from ..model.anthropometry import Anthropometry
from ..atomic_file import atomic_write, atomic_write_text
from ..errors import SolutionFileError
from ..event_codes import closing_events, opening_events
from ..model.gait_domains import Domain, domains_for, sequence_named
from ..model.toe_models import toe_locked
from ..collocation.hermite_simpson import simpson_weights
from ..model.stiffness import DomainStiffness, domain_stiffness, nm_per_rad_to_nm_per_deg
from ..collocation.transcription import StepProblem, Trajectory
from ..model.urdf import to_urdf
from ..verification.checks import Limits
from ..verification.verify import verify_solution
from .active_bounds import acceleration_bounds, active_bounds

UNITS = {'t': 's', 'q': 'm (x, z), rad (angles)', 'dq': 'm/s, rad/s', 'ddq': 'm/s^2, rad/s^2',
         'u': 'N m (joint torques, joint order of coord_names[3:])',
         'f': 'N (ground force on the contact point, world x forward / z up, rows as contacts)',
         'impulse': 'N s (rows as the next domain\'s contacts)', 'durations': 's',
         'stiffness': 'N m/rad (and Nm/deg for display)'}


def is_push_off(domain_name: str) -> bool:
    """Whether the domain's mean stiffness is the representative push-off value: the one
    from toe-joint-off to toe-off, on the toe tip alone (paper: D5, RTJO -> RTO;
    'LTS+RTJO_RTO' where the toe joint rises as the other toe strikes)."""
    return 'RTJO' in opening_events(domain_name) and closing_events(domain_name) == ('RTO',)


@dataclass
class StepSolution:
    model: str
    params: Anthropometry
    traj: Trajectory
    stats: dict
    domain_names: list[str]
    coord_names: list[str]
    urdf: str
    options: dict = field(default_factory=dict)     # SolveOptions the solution was made with
    verification: dict | None = None                # verify.Verification.to_dict(), if run

    @classmethod
    def from_problem(cls, pb: StepProblem, traj: Trajectory, stats: dict,
                     verify: bool = True) -> 'StepSolution':
        """The solution of ``pb``; ``verify``: run the independent check (see verify.py)."""
        # the speed held (None: free) and the travel / step-time bounds of this solve
        stats = dict(stats, speed_target_m_s=pb.speed_target, gait_bounds=pb.gait_bounds())
        sol = cls(pb.p.model, pb.p, traj, stats, [d.name for d in pb.domains],
                  list(pb.walker.coord_names), to_urdf(pb.walker), asdict(pb.opt))
        if verify:
            sol.verify()
        return sol

    def verify(self):
        """Run :func:`verify.verify_solution` (friction as solved), keep and return it."""
        mu = self.options.get('friction', Limits.friction)
        v = verify_solution(self, Limits(friction=mu))
        self.verification = v.to_dict()
        return v

    @property
    def sequence(self) -> str:
        """Name of the contact sequence the step walks (gait_domains.SEQUENCES)."""
        return sequence_named(self.model, self.domain_names)

    @property
    def domains(self) -> tuple[Domain, ...]:
        return domains_for(self.model, self.sequence, toe_locked(self.options))

    @property
    def verified(self) -> bool | None:
        """True / False once checked, None if never checked."""
        return None if self.verification is None else bool(self.verification['verified'])

    # ---------------------------------------------------------------- gait figures
    @property
    def step_time_s(self) -> float:
        return float(np.sum(self.traj.durations))

    @property
    def double_support_s(self) -> float:
        """Time per step [s] with both feet on the ground."""
        return float(sum(T for T, d in zip(self.traj.durations, self.domains)
                         if d.double_support))

    def step_length_m(self, walker) -> float:
        """COM travel over the step [m]."""
        q0, qe = self.traj.q[0][:, 0], self.traj.q[-1][:, -1]
        return float(walker.com(qe)[0] - walker.com(q0)[0])

    def toe_stiffness(self) -> list[DomainStiffness]:
        """Right (stance) toe stiffness per domain; empty for the 7-link model."""
        if 'r_mtp' not in self.coord_names:
            return []
        i = self.coord_names.index('r_mtp')
        iu = i - 3
        k = self.traj.stiffness
        out = []
        for d, (name, q, u) in enumerate(zip(self.domain_names, self.traj.q, self.traj.u)):
            if k is not None and len(k):        # spring toe models: k is a decision variable
                kd = float(k[0 if len(k) == 1 else d])
                out.append(DomainStiffness(name, kd, float(np.max(np.abs(q[i]))), True))
            else:
                out.append(domain_stiffness(name, q[i], u[iu], simpson_weights(q.shape[1])))
        return out

    @property
    def toe_model(self) -> str:
        return self.options.get('toe', 'actuated')

    def push_off_stiffness_nm_per_rad(self, stiffness: list[DomainStiffness] | None = None) -> float:
        """Stiffness of the push-off domain [N m/rad]; NaN if absent or undefined.
        ``stiffness``: an already computed :meth:`toe_stiffness` list."""
        for d in self.toe_stiffness() if stiffness is None else stiffness:
            if is_push_off(d.name):
                return d.stiffness_nm_per_rad
        return math.nan

    def active_bounds(self, walker, tol: float = 1e-4) -> list[str]:
        """Non-physical bounds the solution sits on (:func:`.active_bounds.active_bounds`)."""
        return active_bounds(self, walker, tol)

    def acceleration_bounds(self, rel_tol: float = 1e-3) -> list[str]:
        """Coordinates on the acceleration limit (:func:`.active_bounds.acceleration_bounds`)."""
        return acceleration_bounds(self, rel_tol)

    def summary(self, walker) -> dict:
        T = self.step_time_s
        L = self.step_length_m(walker)
        t_edges = np.concatenate([[0.0], np.cumsum(self.traj.durations)])
        doms = []
        per_domain = self.toe_stiffness()
        stiff = {d.name: d for d in per_domain}
        contacts = {d.name: [{'side': sd, 'point': pt, 'axis': ax} for sd, pt, ax in d.force_rows]
                    for d in self.domains}
        for k, name in enumerate(self.domain_names):
            s = stiff.get(name)
            doms.append({'name': name, 't_start_s': float(t_edges[k]),
                         'contacts': contacts.get(name, []),
                         't_end_s': float(t_edges[k + 1]),
                         'phase_start': float(t_edges[k] / T), 'phase_end': float(t_edges[k + 1] / T),
                         'stiffness_nm_per_rad': None if s is None or not s.defined
                         else s.stiffness_nm_per_rad,
                         'stiffness_nm_per_deg': None if s is None or not s.defined
                         else s.stiffness_nm_per_deg})
        k_po = self.push_off_stiffness_nm_per_rad(per_domain)
        return {
            'model': self.model, 'height_m': self.params.height_m, 'mass_kg': self.params.mass_kg,
            'converged': self.stats['success'], 'ipopt_status': self.stats['status'],
            'iterations': self.stats['iterations'], 'solve_time_s': self.stats['solve_time_s'],
            'cost': self.stats['cost'],
            'max_constraint_violation': self.stats.get('max_constraint_violation'), 'step_length_m': L, 'step_time_s': T,
            'speed_m_s': L / T, 'speed_target_m_s': self.stats.get('speed_target_m_s'),
            'gait_bounds': self.stats.get('gait_bounds'),
            'sequence': self.sequence, 'domains': doms, 'verified': self.verified,
            'active_bounds': self.active_bounds(walker),
            'push_off_stiffness_nm_per_rad': None if math.isnan(k_po) else k_po,
            'push_off_stiffness_nm_per_deg': None if math.isnan(k_po)
            else nm_per_rad_to_nm_per_deg(k_po),
            'coord_names': self.coord_names,
            'toe_model': self.toe_model,
            'toe_stiffness_nm_per_rad': None if self.traj.stiffness is None
            else [float(v) for v in self.traj.stiffness],
        }

    # ---------------------------------------------------------------- storage
    def save(self, json_path: str, walker) -> None:
        """Write the JSON summary and ``<json_path>.npz`` with every array (atomically)."""
        os.makedirs(os.path.dirname(os.path.abspath(json_path)), exist_ok=True)
        doc = self.summary(walker)
        doc['units'] = UNITS
        doc['events'] = self.events()
        doc['options'] = self.options
        doc['verification'] = self.verification
        doc['params'] = self.params.to_dict()
        doc['urdf'] = self.urdf
        npz = os.path.splitext(json_path)[0] + '.npz'
        doc['arrays'] = os.path.basename(npz)
        arrays = {}
        for k, name in enumerate(self.domain_names):
            for key in ('t', 'q', 'dq', 'ddq', 'u', 'f'):
                arrays[f'{k}_{key}'] = getattr(self.traj, key)[k]
        arrays['durations'] = self.traj.durations
        if self.traj.stiffness is not None:
            arrays['toe_stiffness'] = self.traj.stiffness
        for i, lam in enumerate(self.traj.impulses or []):
            arrays[f'impulse_{i}'] = lam
        for key in ('x', 'lam_g'):                     # NLP vectors, for exact warm starts
            if getattr(self.traj, key) is not None:
                arrays[key] = getattr(self.traj, key)
        atomic_write(npz, lambda f: np.savez(f, **arrays))
        atomic_write_text(json_path, json.dumps(doc, indent=1))

    def events(self) -> list[dict]:
        """Per event between domains: name, whether it is an impact, and for impacts the
        impulse rows (the next domain's contacts) with the impulses [N s] if known."""
        doms = self.domains
        imp = iter(self.traj.impulses or [])
        out = []
        for d, dom in enumerate(doms[:-1]):
            e = {'name': dom.event, 'after_domain': dom.name, 'impact': dom.impact}
            if dom.impact:
                e['impulse_rows'] = [{'side': sd, 'point': pt, 'axis': ax}
                                     for sd, pt, ax in doms[d + 1].force_rows]
                lam = next(imp, None)
                e['impulse_ns'] = None if lam is None else [float(v) for v in lam]
            out.append(e)
        return out

    @classmethod
    def load(cls, json_path: str) -> 'StepSolution':
        """Read a saved solution; SolutionFileError if missing, unreadable or inconsistent."""
        try:
            return cls._load(json_path)
        except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile) as exc:
            raise SolutionFileError(f'{json_path}: cannot read solution '
                                    f'({type(exc).__name__}: {exc})') from exc

    @classmethod
    def _load(cls, json_path: str) -> 'StepSolution':
        with open(json_path) as f:
            doc = json.load(f)
        data = np.load(os.path.join(os.path.dirname(os.path.abspath(json_path)), doc['arrays']))
        n = len(doc['domains'])
        arrays = {key: [data[f'{k}_{key}'] for k in range(n)]
                  for key in ('t', 'q', 'dq', 'ddq', 'u', 'f')}
        n_imp = sum(1 for e in doc.get('events', []) if e.get('impact'))
        impulses = [data[f'impulse_{i}'] for i in range(n_imp)] \
            if n_imp and 'impulse_0' in data else None
        traj = Trajectory(**arrays, durations=data['durations'],
                          x=data['x'] if 'x' in data else None,
                          lam_g=data['lam_g'] if 'lam_g' in data else None,
                          impulses=impulses,
                          stiffness=data['toe_stiffness'] if 'toe_stiffness' in data else None)
        stats = {'success': doc['converged'], 'status': doc['ipopt_status'],
                 'iterations': doc['iterations'], 'solve_time_s': doc['solve_time_s'],
                 'cost': doc['cost'],
                 'max_constraint_violation': doc.get('max_constraint_violation'),
                 'speed_target_m_s': doc.get('speed_target_m_s'),
                 'gait_bounds': doc.get('gait_bounds')}
        return cls(doc['model'], Anthropometry(**doc['params']), traj, stats,
                   [d['name'] for d in doc['domains']], doc['coord_names'], doc['urdf'],
                   doc.get('options') or {}, doc.get('verification'))
