"""Figures of a solved step: toe angle / torque / stiffness over the gait cycle (the paper's
Fig. 4) and a stick-figure sequence of the step. Matplotlib, Agg backend, PNG files."""
from __future__ import annotations

import os

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .solution import StepSolution  # noqa: E402
from .stiffness import DEG, profile  # noqa: E402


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
