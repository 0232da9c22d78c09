"""Figures of a solved step: toe angle / torque / stiffness over the gait cycle (the paper's
Fig. 4), a stick-figure sequence of the step, sweep and spring-curve figures. Matplotlib, Agg
backend, PNG files."""
from __future__ import annotations

import os

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .solutions.solution import StepSolution  # noqa: E402
from .model.stiffness import DEG, profile  # noqa: E402


def _cycle(sol: StepSolution):
    """Concatenated gait-cycle fraction [%] and per-domain boundaries [%]."""
    T = sol.step_time_s
    t = np.concatenate(sol.traj.t)
    edges = np.concatenate([[0.0], np.cumsum(sol.traj.durations)]) / T * 100
    return t / T * 100, edges


def _event_lines(ax, sol: StepSolution, edges):
    for name, x in zip(['LTO'] + [n.split('_')[1] for n in sol.domain_names], edges):
        ax.axvline(x, color='0.6', lw=0.8, ls='--')
        ax.text(x, 1.0, name, transform=ax.get_xaxis_transform(), ha='center', va='bottom',
                fontsize=7, color='0.3')


def plot_toe_stiffness(sol: StepSolution, path: str) -> str:
    """Right toe angle [deg], torque [N m] and stiffness [Nm/deg, log axis] vs gait cycle."""
    i = sol.coord_names.index('r_mtp')
    theta = np.concatenate([q[i] for q in sol.traj.q])
    tau = np.concatenate([u[i - 3] for u in sol.traj.u])
    k = profile(theta, tau) * DEG
    x, edges = _cycle(sol)
    fig, axes = plt.subplots(3, 1, figsize=(6.4, 7.2), sharex=True)
    axes[0].plot(x, theta / DEG, 'k.-')
    axes[0].set_ylabel('toe angle [deg]\n(+ dorsiflexion)')
    axes[1].plot(x, tau, 'k.-')
    axes[1].set_ylabel('toe torque [N m]')
    pos = np.where(k > 0, k, np.nan)
    axes[2].semilogy(x, pos, 'k.-', label='k = -torque/angle > 0')
    if np.any(k < 0):
        axes[2].semilogy(x, np.where(k < 0, -k, np.nan), 'r.', label='|k|, k < 0 (not spring-like)')
    for s in sol.toe_stiffness():
        j = sol.domain_names.index(s.name)
        if s.defined and s.stiffness_nm_per_deg > 0:
            axes[2].hlines(s.stiffness_nm_per_deg, edges[j], edges[j + 1], colors='b', lw=2)
    axes[2].set_ylabel('toe stiffness [Nm/deg]')
    axes[2].set_xlabel('gait cycle [% of step, LTO to RTO]')
    axes[2].legend(fontsize=7, loc='lower left')
    for ax in axes:
        _event_lines(ax, sol, edges)
        ax.grid(alpha=0.3)
    fig.suptitle(f'{sol.model} {sol.params.height_m:.2f} m / {sol.params.mass_kg:.0f} kg: toe '
                 'joint (blue: per-domain least-squares stiffness)', fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_stick_figure(sol: StepSolution, walker, path: str, frames: int = 12) -> str:
    """Walker drawn at evenly spaced instants of the step, shifted apart for legibility."""
    q = np.concatenate(sol.traj.q, axis=1)
    t = np.concatenate(sol.traj.t)
    idx = np.unique(np.searchsorted(t, np.linspace(t[0], t[-1], frames)).clip(0, len(t) - 1))
    fig, ax = plt.subplots(figsize=(10, 3.6))
    colors = plt.cm.viridis(np.linspace(0, 1, len(idx)))
    for n, (j, c) in enumerate(zip(idx, colors)):
        pts = walker.segment_points(q[:, j])
        shift = np.array([0.35 * n, 0.0])
        trunk = np.array([pts['hip'], pts['head']]) + shift
        ax.plot(trunk[:, 0], trunk[:, 1], color=c, lw=2)
        for side, ls in (('r', '-'), ('l', ':')):
            chain = ['hip'] + [f'{side}_{k}' for k in ('knee', 'ankle', 'heel', 'mtp', 'toe')]
            xy = np.array([pts[k] for k in chain]) + shift
            # ankle -> heel -> mtp -> toe closes the foot; draw ankle to mtp as well
            ax.plot(xy[:, 0], xy[:, 1], color=c, lw=1.5, ls=ls)
            ax.plot([xy[2, 0], xy[4, 0]], [xy[2, 1], xy[4, 1]], color=c, lw=1.0, ls=ls)
        ax.text(shift[0] + pts['hip'][0], -0.08, f'{t[j]:.2f} s', fontsize=7, ha='center')
    ax.axhline(0, color='k', lw=0.8)
    ax.set_aspect('equal')
    ax.set_xlabel('x [m] (frames shifted by 0.35 m each)')
    ax.set_ylabel('z [m]')
    ax.set_title(f'{sol.model}: one step, left toe-off to right toe-off (solid: right leg)',
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_solution(sol: StepSolution, walker, out_dir: str) -> list[str]:
    """All figures of a solution into ``out_dir``; returns the written paths."""
    os.makedirs(out_dir, exist_ok=True)
    stem = f'{sol.model}_{sol.params.height_m:.2f}m_{sol.params.mass_kg:.0f}kg'
    out = [plot_stick_figure(sol, walker, os.path.join(out_dir, f'{stem}_step.png'))]
    if 'r_mtp' in sol.coord_names:
        out.append(plot_toe_stiffness(sol, os.path.join(out_dir, f'{stem}_toe_stiffness.png')))
    return out


def plot_sweep(doc: dict, out_dir: str) -> list[str]:
    """Figures of a sweep document (toe_opt.tuning.sweep.to_json): cost, gait and push-off k
    against height and mass, and the per-subject push-off k with the preferred spring."""
    os.makedirs(out_dir, exist_ok=True)
    pts = doc['points']
    paths = []
    keys = [('cost', 'cost [-]'), ('step_length_m', 'step length [m]'),
            ('speed_m_s', 'speed [m/s]'), ('push_off_nm_per_deg', 'push-off k [Nm/deg]')]
    for axis, xkey, unit in (('height', 'height_m', 'height [m]'), ('mass', 'mass_kg', 'mass [kg]')):
        rows = sorted([p for p in pts if p['role'] in (axis, 'nominal')], key=lambda p: p[xkey])
        if len(rows) < 2:
            continue
        fig, axes = plt.subplots(1, len(keys), figsize=(4 * len(keys), 3.4))
        for ax, (k, label) in zip(axes, keys):
            ok = [p for p in rows if p['converged'] and p[k] is not None]
            bad = [p for p in rows if not p['converged']]
            ax.plot([p[xkey] for p in ok], [p[k] for p in ok], 'ko-', ms=4)
            for p in bad:
                ax.axvline(p[xkey], color='r', lw=0.8, ls=':')
            ax.set_xlabel(unit)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        s = doc['sensitivity'].get(axis, {})
        fig.suptitle(f'{doc["model"]}: sweep over {axis} (red: not converged); S = ' + ', '.join(
            f'{k} {v:.2f}' for k, v in s.items() if v is not None), fontsize=9)
        fig.tight_layout()
        path = os.path.join(out_dir, f'sweep_{axis}.png')
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    subj = [p for p in pts if p['role'] == 'subject' and p['converged']
            and p['push_off_nm_per_deg'] is not None]
    if subj and doc.get('subjects'):
        fig, ax = plt.subplots(figsize=(6, 4))
        for p in subj:
            info = doc['subjects'][p['label']]
            best = max(info['preference'], key=info['preference'].get) if info['preference'] \
                else None
            ax.scatter(p['height_m'], p['push_off_nm_per_deg'], c='k', s=14)
            if best:
                ax.annotate(f'{p["label"]} likes {best}', (p['height_m'], p['push_off_nm_per_deg']),
                            fontsize=6)
        ax.set_xlabel('height [m]')
        ax.set_ylabel('optimal push-off stiffness [Nm/deg]')
        ax.set_title('per-subject push-off stiffness and the preferred condition', fontsize=9)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        path = os.path.join(out_dir, 'subjects.png')
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def plot_spring_curve(doc: dict, out_dir: str) -> str:
    """J(k) of a spring-curve document (toe_opt.tuning.spring_curve.curve_json) with the tested
    springs marked, and heel-off / stance against k (PNG)."""
    import math
    from .tuning.curve_result import TESTED_NM_PER_DEG
    os.makedirs(out_dir, exist_ok=True)
    pts = [q for q in doc['points'] if q['cost'] is not None]
    finite = [q for q in pts if q['k_nm_per_deg'] != 'inf']
    locked = [q for q in pts if q['k_nm_per_deg'] == 'inf']
    x_inf = 1.15 * max([q['k_nm_per_deg'] for q in finite] + [1.0])
    xs = lambda rows: [x_inf if q['k_nm_per_deg'] == 'inf' else q['k_nm_per_deg']  # noqa: E731
                       for q in rows]
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.8))
    for ax, key, label in ((axes[0], 'cost', 'J (sum of squared torques / m g)'),
                           (axes[1], 'heel_off_pct_gait_cycle', 'heel-off [% gait cycle]'),
                           (axes[2], 'stance_pct_gait_cycle', 'stance [% gait cycle]')):
        ax.plot(xs(finite), [q[key] for q in finite], 'ko-', ms=4, label='passive spring')
        if locked:
            ax.plot(xs(locked), [q[key] for q in locked], 'ks', ms=6, label='locked (inf)')
        for k in TESTED_NM_PER_DEG:
            ax.axvline(x_inf if math.isinf(k) else k, color='tab:blue', lw=0.8, ls=':')
        ax.set_xlabel('toe stiffness k [Nm/deg] (dotted: tested springs)')
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ys = [q[key] for q in pts if q[key] is not None]
        ax.ticklabel_format(axis='y', useOffset=False)
        if ys and max(ys) - min(ys) < 0.05 * max(1.0, abs(max(ys))):      # flat: say so
            ax.set_ylim(min(ys) - 1.0, max(ys) + 1.0)
    o = doc['optimum']
    if o['k_nm_per_deg'] is not None and o['cost'] is not None:
        axes[0].plot([o['k_nm_per_deg']], [o['cost']], 'r*', ms=12, label='free-k optimum k*')
    axes[0].legend(fontsize=8)
    fig.suptitle(f'{doc["model"]} {doc["height_m"]:.2f} m / {doc["mass_kg"]:.0f} kg: '
                 f'optimal effort against a passive toe spring')
    fig.tight_layout()
    path = os.path.join(out_dir, 'spring_curve.png')
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
