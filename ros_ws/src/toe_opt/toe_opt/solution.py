"""A solved step as a saveable result: JSON summary + arrays in an .npz beside it."""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass

import numpy as np

from .anthropometry import Anthropometry
from .hermite_simpson import simpson_weights
from .stiffness import DomainStiffness, domain_stiffness, nm_per_rad_to_nm_per_deg
from .transcription import StepProblem, Trajectory
from .urdf import to_urdf

# Domain whose mean stiffness is the representative push-off value (paper: D5, RTJO -> RTO).
PUSH_OFF_DOMAIN = 'RTJO_RTO'


@dataclass
class StepSolution:
    model: str
    params: Anthropometry
    traj: Trajectory
    stats: dict
    domain_names: list[str]
    coord_names: list[str]
    urdf: str

    @classmethod
    def from_problem(cls, pb: StepProblem, traj: Trajectory, stats: dict) -> 'StepSolution':
        return cls(pb.p.model, pb.p, traj, stats, [d.name for d in pb.domains],
                   list(pb.walker.coord_names), to_urdf(pb.walker))

    # ---------------------------------------------------------------- gait figures
    @property
    def step_time_s(self) -> float:
        return float(np.sum(self.traj.durations))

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
        out = []
        for name, q, u in zip(self.domain_names, self.traj.q, self.traj.u):
            out.append(domain_stiffness(name, q[i], u[iu], simpson_weights(q.shape[1])))
        return out

    def push_off_stiffness_nm_per_rad(self, stiffness: list[DomainStiffness] | None = None) -> float:
        """Stiffness of the push-off domain [N m/rad]; NaN if absent or undefined.
        ``stiffness``: an already computed :meth:`toe_stiffness` list."""
        for d in self.toe_stiffness() if stiffness is None else stiffness:
            if d.name == PUSH_OFF_DOMAIN:
                return d.stiffness_nm_per_rad
        return math.nan

    def summary(self, walker) -> dict:
        T = self.step_time_s
        L = self.step_length_m(walker)
        t_edges = np.concatenate([[0.0], np.cumsum(self.traj.durations)])
        doms = []
        per_domain = self.toe_stiffness()
        stiff = {d.name: d for d in per_domain}
        for k, name in enumerate(self.domain_names):
            s = stiff.get(name)
            doms.append({'name': name, 't_start_s': float(t_edges[k]),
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
            'speed_m_s': L / T, 'domains': doms,
            'push_off_stiffness_nm_per_rad': None if math.isnan(k_po) else k_po,
            'push_off_stiffness_nm_per_deg': None if math.isnan(k_po)
            else nm_per_rad_to_nm_per_deg(k_po),
            'coord_names': self.coord_names,
        }

    # ---------------------------------------------------------------- storage
    def save(self, json_path: str, walker) -> None:
        """Write the JSON summary and ``<json_path>.npz`` with every array (atomically)."""
        os.makedirs(os.path.dirname(os.path.abspath(json_path)), exist_ok=True)
        doc = self.summary(walker)
        doc['params'] = self.params.to_dict()
        doc['urdf'] = self.urdf
        npz = os.path.splitext(json_path)[0] + '.npz'
        doc['arrays'] = os.path.basename(npz)
        arrays = {}
        for k, name in enumerate(self.domain_names):
            for key in ('t', 'q', 'dq', 'ddq', 'u', 'f'):
                arrays[f'{k}_{key}'] = getattr(self.traj, key)[k]
        arrays['durations'] = self.traj.durations
        for key in ('x', 'lam_g'):                     # NLP vectors, for exact warm starts
            if getattr(self.traj, key) is not None:
                arrays[key] = getattr(self.traj, key)
        tmp = npz + '.tmp.npz'
        np.savez(tmp, **arrays)
        os.replace(tmp, npz)
        tmp = json_path + '.tmp'
        with open(tmp, 'w') as f:
            json.dump(doc, f, indent=1)
        os.replace(tmp, json_path)

    @classmethod
    def load(cls, json_path: str) -> 'StepSolution':
        with open(json_path) as f:
            doc = json.load(f)
        data = np.load(os.path.join(os.path.dirname(os.path.abspath(json_path)), doc['arrays']))
        n = len(doc['domains'])
        traj = Trajectory(**{key: [data[f'{k}_{key}'] for k in range(n)]
                             for key in ('t', 'q', 'dq', 'ddq', 'u', 'f')},
                          durations=data['durations'],
                          x=data['x'] if 'x' in data else None,
                          lam_g=data['lam_g'] if 'lam_g' in data else None)
        stats = {'success': doc['converged'], 'status': doc['ipopt_status'],
                 'iterations': doc['iterations'], 'solve_time_s': doc['solve_time_s'],
                 'cost': doc['cost'],
                 'max_constraint_violation': doc.get('max_constraint_violation')}
        return cls(doc['model'], Anthropometry(**doc['params']), traj, stats,
                   [d['name'] for d in doc['domains']], doc['coord_names'], doc['urdf'])
