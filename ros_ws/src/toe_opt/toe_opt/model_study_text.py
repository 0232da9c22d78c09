"""The model study's results as the text the CLI prints: per variant the points, every
sequence tried at each condition (cost, converged / verified, mesh), the Total group's
errors and trends, the joint-curve fits and the ranking (units as in the
JSON: %, s, m, deg)."""
from __future__ import annotations


def _f(v, nd=1):
    return '—' if v is None else f'{v:.{nd}f}'


def summary_lines(doc: dict) -> list[str]:
    """The scoreboard as text (per variant: points, then Total-group errors and trends)."""
    out = [f'wall time {doc.get("wall_time_s", 0):.0f} s ({doc["machine"]})']
    for v in doc['variants']:
        out.append(f'{v["name"]}:')
        out.append(f'  {"cond":>5} {"verified":>8} {"sequence":<13} {"cost":>8} {"stance%":>8} '
                   f'{"HO%":>6} {"stance s":>8} {"step m":>7} {"toe deg":>7}  bounds')
        for p in v['points']:
            out.append(f'  {p["condition"]:>5} {str(p["verified"]):>8} '
                       f'{p["sequence"] or "—":<13} {_f(p["cost"], 4):>8} '
                       f'{_f(p["stance_pct_gait_cycle"]):>8} '
                       f'{_f(p["heel_off_pct_gait_cycle"]):>6} {_f(p["stance_time_s"], 3):>8} '
                       f'{_f(p["step_length_m"], 3):>7} {_f(p["peak_toe_angle_deg"]):>7}  '
                       f'{", ".join(p["active_bounds"]) or "none"}')
        out.extend(tried_lines(v['points']))
        for r in v.get('scoreboard', []):
            if r['group'] != 'Total':
                continue
            errs = ' '.join(_f(e, 2) for e in r['error'])
            out.append(f'  {r["quantity"]:<24} error {errs}  rho model {_f(r["model_rho"], 2)} '
                       f'study {_f(r["study_rho"], 2)}  {"agree" if r["agree"] else "disagree"}')
        for r in v.get('curve_scores', []):
            if r['group'] != 'Total':
                continue
            per = ' '.join(f'{c}:{_f(f[r["scored"]], 2)}' for c, f in r['per_condition'].items())
            rms = ' '.join(_f(f['rms_shape_deg' if r['scored'] == 'r2_shape' else 'rms_deg'])
                           for f in r['per_condition'].values())
            out.append(f'  {r["joint"] + " curve":<24} {r["scored"]} {per}  mean '
                       f'{_f(r["mean_r2"], 2)}  RMS deg {rms}')
        for r in v.get('ranking', []):
            if r['group'] == 'Total':
                out.append(f'  ranking by cost {r["model_ranking"]}  by preference '
                           f'{r["preference_ranking"]}  rho {_f(r["rho"], 2)}')
    return out


def _mark(ok: bool) -> str:
    return 'y' if ok else 'n'


def tried_lines(points: list[dict]) -> list[str]:
    """Every sequence tried at each condition: cost, converged/verified (y/n) and the
    points per domain it ended on; the winner is marked ``*``."""
    out = []
    for p in points:
        for seq, t in (p.get('sequences_tried') or {}).items():
            mesh = t.get('domain_points') or t.get('nodes_per_domain')
            win = '*' if seq == p.get('sequence') else ' '
            out.append(f'  {win}{p["condition"]:>5} {seq:<13} {_f(t.get("cost"), 4):>8} '
                       f'converged {_mark(t.get("converged"))} verified '
                       f'{_mark(t.get("verified"))}  points {mesh}')
    return out
