"""Sensitivity sweeps over height and mass, on Dask, with warm-start continuation.

The paper's design (Table 4): heights at the nominal mass and masses at the nominal height.
Points form chains leading away from the nominal subject (1.83 m, 80 kg); each point is a
Dask task that depends on its neighbour one step closer to the nominal one and warm-starts
from the nearest *converged* solution along its chain. Chains run in parallel on the Dask
workers (a LocalCluster over this machine's cores by default, or a scheduler address).
Every point is reported, converged or not, with its IPOPT status; none is retried.
"""
from __future__ import annotations

import math
import time
import uuid
from dataclasses import asdict, dataclass

import numpy as np

NOMINAL = (1.83, 80.0)

# per worker process: one StepProblem (and its cached IPOPT solvers) per model and options
_PROBLEMS: dict = {}


@dataclass
class PointResult:
    height_m: float
    mass_kg: float
    converged: bool
    status: str
    iterations: int
    solve_time_s: float
    cost: float
    step_length_m: float
    speed_m_s: float
    step_time_s: float
    push_off_nm_per_deg: float | None
    warm_from: tuple | None          # (height, mass) of the solution it started from
    role: str = 'sweep'              # 'nominal', 'height', 'mass', 'subject'
    label: str = ''
    verified: bool = False           # passed toe_opt.verification.verify (independent physics check)
    verification: str = ''           # 'verified' or the failed checks


def parse_range(spec: str) -> list[float]:
    """'1.62:1.83:0.02' -> [1.62, 1.64, ..., 1.82, 1.83] (the end always included);
    '75,80,85' -> a list; '80' -> [80]."""
    if ':' in spec:
        a, b, step = (float(v) for v in spec.split(':'))
        if step <= 0 or b < a:
            raise ValueError(f'bad range {spec!r}: need start <= end and step > 0')
        n = int(math.floor((b - a) / step + 1e-9))
        vals = [round(a + k * step, 10) for k in range(n + 1)]
        if abs(vals[-1] - b) > 1e-9:
            vals.append(b)
        return vals
    return [float(v) for v in spec.split(',') if v.strip()]


def solve_point(model: str, options: dict, height: float, mass: float, parent,
                role: str = 'sweep', label: str = ''):
    """One sweep point (runs on a Dask worker). ``parent``: the result tuple of the
    neighbour task, or None for the nominal point (built-in guess). Returns
    (PointResult, warm source) where the warm source is this point's solution if it
    converged, else the one it inherited."""
    from ..model.anthropometry import Anthropometry
    from ..solutions.reference import builtin_guess
    from ..solutions.solution import StepSolution
    params = Anthropometry.from_subject(height, mass, model)
    pb = _problem(model, options, params)
    source = parent[1] if parent is not None else None
    if source is not None:
        traj, src_params = source
        pb.warm_start(traj, src_params)
        warm_from = (src_params.height_m, src_params.mass_kg)
    else:
        builtin_guess(pb)
        warm_from = None
    from ..verification.checks import verification_note
    traj, stats = pb.solve()
    sol = StepSolution.from_problem(pb, traj, stats)
    s = sol.summary(pb.walker)
    res = PointResult(height, mass, bool(stats['success']), stats['status'],
                      stats['iterations'], stats['solve_time_s'], s['cost'], s['step_length_m'],
                      s['speed_m_s'], s['step_time_s'], s['push_off_stiffness_nm_per_deg'],
                      warm_from, role, label, *verification_note(sol.verification))
    return res, ((traj, params) if stats['success'] else source)


def _problem(model: str, options: dict, params=None):
    from ..model.anthropometry import Anthropometry
    from ..collocation.transcription import SolveOptions, StepProblem
    params = params or Anthropometry.from_subject(*NOMINAL, model)
    opts = SolveOptions(**options)
    key = (model, repr(opts))
    pb = _PROBLEMS.get(key)
    if pb is None:
        pb = _PROBLEMS[key] = StepProblem(params, opts)
    pb.set_subject(params)
    return pb


def prewarm(model: str, options: dict) -> float:
    """Build this worker's solvers (run on every worker before the points, so the set-up of
    all workers overlaps); returns the seconds it took."""
    from ..solutions.reference import load_reference
    t0 = time.perf_counter()
    pb = _problem(model, options)
    pb.prepare(True)
    ref = load_reference(model)
    if ref is None or ref.traj.q[0].shape[1] != pb.opt.nodes_per_domain:
        pb.prepare(False)                  # the nominal point then starts cold
    return time.perf_counter() - t0


def _chain(values: list[float], nominal: float) -> list[list[float]]:
    """Values split into chains moving away from the nominal one (excluded)."""
    below = sorted([v for v in values if v < nominal - 1e-9], reverse=True)
    above = sorted([v for v in values if v > nominal + 1e-9])
    return [c for c in (below, above) if c]


def run_sweep(model: str, heights: list[float], masses: list[float], options: dict,
              client, subjects: list[tuple[str, float, float]] = (), progress=None):
    """Build the task graph and compute it on ``client`` (a dask.distributed Client).
    Returns the list of PointResult in submission order."""
    from dask.distributed import as_completed
    h0, m0 = NOMINAL
    client.run(prewarm, model, options)        # every worker builds its solvers at once
    run = uuid.uuid4().hex[:8]                 # task keys unique to this sweep
    futures = []
    by_point = {}
    nominal = client.submit(solve_point, model, options, h0, m0, None, 'nominal',
                            pure=False, key=f'point-{run}-{h0}-{m0}')
    futures.append(nominal)
    by_point[(h0, m0)] = nominal
    for axis, values in (('height', heights), ('mass', masses)):
        for chain in _chain(values, h0 if axis == 'height' else m0):
            parent = nominal
            for v in chain:
                h, m = (v, m0) if axis == 'height' else (h0, v)
                parent = client.submit(solve_point, model, options, h, m, parent, axis,
                                       pure=False, key=f'point-{run}-{h}-{m}')
                futures.append(parent)
                by_point[(h, m)] = parent
    # subjects: each from the sweep point nearest in (height, mass), else the nominal one
    grid = list(by_point)
    for name, h, m in subjects:
        near = min(grid, key=lambda p: ((p[0] - h) / h0) ** 2 + ((p[1] - m) / m0) ** 2)
        parent = by_point.get(near, nominal)
        futures.append(client.submit(solve_point, model, options, h, m, parent, 'subject',
                                     name, pure=False, key=f'subject-{run}-{name}'))
    done = 0
    for _f in as_completed(futures):
        done += 1
        if progress is not None:
            progress(done, len(futures))
    return [f.result()[0] for f in futures]


def sensitivity(results: list[PointResult], axis: str) -> dict:
    """S = (dy/y0)/(dx/x0) per output, as the least-squares slope through the origin of
    relative output change on relative parameter change over the converged and verified
    points of one axis (the paper's coefficients, Table 4)."""
    nom = next((r for r in results if r.role == 'nominal' and r.converged and r.verified), None)
    pts = [r for r in results if r.role == axis and r.converged and r.verified]
    if nom is None or not pts:
        return {}
    x0 = nom.height_m if axis == 'height' else nom.mass_kg
    dx = np.array([((r.height_m if axis == 'height' else r.mass_kg) - x0) / x0 for r in pts])
    out = {}
    for key in ('cost', 'step_length_m', 'speed_m_s', 'step_time_s', 'push_off_nm_per_deg'):
        y0 = getattr(nom, key)
        ys = [getattr(r, key) for r in pts]
        if y0 is None or y0 == 0 or any(y is None for y in ys):
            out[key] = None
            continue
        dy = (np.array(ys, float) - y0) / y0
        out[key] = float(np.sum(dx * dy) / np.sum(dx * dx))
    return out


def to_json(results: list[PointResult], model: str, options: dict, wall_s: float,
            workers: int) -> dict:
    return {
        'model': model, 'options': options, 'wall_time_s': wall_s, 'workers': workers,
        'points': [asdict(r) for r in results],
        'n_points': len(results), 'n_converged': sum(r.converged for r in results),
        'n_verified': sum(r.converged and r.verified for r in results),
        'sensitivity': {'height': sensitivity(results, 'height'),
                        'mass': sensitivity(results, 'mass')},
        'paper_sensitivity_height': {'cost': 0.36, 'step_length_m': 0.51, 'speed_m_s': 0.73},
        'generated': time.strftime('%Y-%m-%dT%H:%M:%S'),
    }
