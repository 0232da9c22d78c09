"""The per-subject spring curves in one figure (PNG): each body's effort at the tested springs
relative to its own locked toe, and k* against height. Reads the JSON that ``spring_curve
--subjects`` writes (costs dimensionless, k in Nm/deg for display)."""
from __future__ import annotations

import os

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402


def _relative(row: dict) -> tuple[list, list, dict | None]:
    """The verified finite springs of one subject as (k [Nm/deg], J / J_locked) and its
    verified k* (None when the locked toe or k* did not verify)."""
    pts = {q['k_nm_per_deg']: q for q in row['points']}
    locked = pts.get('inf')
    if locked is None or not locked['verified']:
        return [], [], None
    ks = sorted(k for k, q in pts.items() if k != 'inf' and q['verified'])
    rel = [pts[k]['cost'] / locked['cost'] for k in ks]
    o = row.get('optimum') or {}
    star = None
    if o.get('verified') and o.get('cost') is not None and o.get('k_nm_per_deg') is not None:
        star = {'k': o['k_nm_per_deg'], 'rel': o['cost'] / locked['cost']}
    return ks, rel, star


def plot_subject_curves(doc: dict, out_dir: str) -> str:
    """Left: J(k) / J(locked toe) per subject (a line per body, coloured by height; the star
    its k*; unverified points left out). Right: k* [Nm/deg] against height, marker area by
    mass. Writes ``spring_curve_subjects.png`` in ``out_dir`` and returns its path."""
    os.makedirs(out_dir, exist_ok=True)
    rows = doc['subjects']
    heights = [r['height_m'] for r in rows] or [1.0]
    lo, hi = min(heights), max(heights)
    cmap = plt.get_cmap('viridis')
    colour = lambda h: cmap(0.5 if hi == lo else (h - lo) / (hi - lo))  # noqa: E731
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.4))
    shown = 0
    for r in rows:
        ks, rel, star = _relative(r)
        c = colour(r['height_m'])
        if ks:
            ax.plot(ks, rel, 'o-', color=c, ms=3, lw=1, alpha=0.85)
            shown += 1
        if star is not None:
            ax.plot([star['k']], [star['rel']], '*', color=c, ms=9, mec='k', mew=0.4)
            bx.scatter([r['height_m']], [star['k']], s=4 * r['mass_kg'], color=c,
                       edgecolor='k', lw=0.4)
            bx.annotate(f'S{r["subject"]}', (r['height_m'], star['k']), fontsize=7,
                        xytext=(4, 3), textcoords='offset points')
    ax.axhline(1.0, color='k', lw=1, ls='--', label='locked toe (each body\'s own)')
    ax.set_xlabel('toe stiffness k [Nm/deg] (stars: free-k optimum k*)')
    ax.set_ylabel('J / J(locked toe)  (verified points)')
    left_out = sum(not q['verified'] for r in rows for q in r['points'])
    ax.set_title(f'{shown} of {len(rows)} subjects with a verified locked toe and spring; '
                 f'{left_out} unverified points left out', fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc='upper left')
    bx.set_xlabel('height [m] (marker area: mass)')
    bx.set_ylabel('k* [Nm/deg]')
    bx.set_title('free-k optimum per subject (verified)', fontsize=9)
    bx.grid(alpha=0.3)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(lo, hi))
    fig.colorbar(sm, ax=bx, label='height [m]')
    fig.suptitle('Spring curves of the study subjects (9-link walker, each at its own height '
                 'and mass)', fontsize=10)
    fig.tight_layout()
    path = os.path.join(out_dir, 'spring_curve_subjects.png')
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
