"""``ros2 run toe_opt verify SOLUTION.json``: check a saved step independently of the NLP.

Prints every check (momentum per interval and impact, energy balance, forward simulation,
contacts between the points) against its limit. ``--json OUT`` writes the full report.
Exit status 0 when verified, 1 when not, 2 when the file cannot be read or checked.
"""
from __future__ import annotations

import argparse
import sys

from .errors import ToeOptError
from .solutions.solution import StepSolution
from .solutions.solution_cache import write_json_atomic


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='verify', description=__doc__.splitlines()[0])
    ap.add_argument('solution', help='a solution JSON written by solve / sweep / the node')
    ap.add_argument('--json', help='write the report (checks + per-interval details) here')
    args = ap.parse_args(argv)
    try:
        sol = StepSolution.load(args.solution)
        v = sol.verify()
    except ToeOptError as exc:
        print(f'verify: error: {exc}', file=sys.stderr)
        return 2
    print(f'{sol.model} {sol.params.height_m:.2f} m / {sol.params.mass_kg:.1f} kg, '
          f'{sol.traj.q[0].shape[1]} points per domain, cost {sol.stats["cost"]:.4g}')
    print(v.report())
    fw = v.details['forward_simulation']
    print('  open loop over each domain (fastest unstable mode, growth over the domain, '
          'COM error at its end):')
    for d in fw:
        print(f'    {d["domain"]:<10} {d["fastest_unstable_rate_1_s"]:6.1f} /s '
              f'x{d["open_loop_amplification"]:<10.3g} {d["open_loop_com_position_error_m"]:.2e} m '
              f'{d["open_loop_com_velocity_error_m_s"]:.2e} m/s')
    print(f'  vertical support over the step: {v.details["vertical_support_fraction"]:.4f} '
          f'of m g T')
    if args.json:
        write_json_atomic(args.json, v.to_dict())
        print(f'wrote {args.json}')
    return 0 if v.verified else 1


def entry() -> int:
    """Console entry point: a closed pipe (``| head``) ends the output quietly."""
    try:
        return main()
    except BrokenPipeError:
        sys.stderr.close()
        return 1


if __name__ == '__main__':
    sys.exit(entry())
