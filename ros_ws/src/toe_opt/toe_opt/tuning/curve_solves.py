"""The solves of a spring curve (:mod:`.spring_curve`): the passive-toe 9-link problem and the
7-link locked toe of one subject, and the independent pieces of the curve (a continuation
chain, reference starts, the locked toe, a free-k solve) run in this process or in a pool
process that keeps its solvers between pieces. Stiffness k in N m/rad."""
from __future__ import annotations

import math
from typing import Callable

from ..collocation.ipopt_solver import derivatives_note
from ..collocation.transcription import SolveOptions, StepProblem
from ..model.anthropometry import Anthropometry
from ..model.stiffness import DEG
from ..solutions.reference import load_reference
from ..solutions.solution import StepSolution
from ..verification.checks import verification_note
from .curve_result import Start, nm_per_deg_label

HEARTBEAT_S = 8.0              # a long solve logs its progress this often

Log = Callable[[str], None]


class Runner:
    """The passive-toe 9-link StepProblem, the 7-link one for the locked toe, and the solves
    of the curve."""

    def __init__(self, params: Anthropometry, options: SolveOptions, log: Log):
        self.pb = StepProblem(params, options)
        self.params, self.log = params, log
        t = self.pb.prepare(False, log)
        log(f'  solver ready in {t:.1f} s (derivatives: {derivatives_note(self.pb)})')
        self.ref = load_reference(params.model, 'passive') or load_reference(params.model)
        self.options = options
        self._rigid: StepProblem | None = None

    def set_subject(self, params: Anthropometry) -> None:
        """Solve for another body from now on (same model and options; no rebuild)."""
        self.params = params
        self.pb.set_subject(params)
        if self._rigid is not None:
            self._rigid.set_subject(
                Anthropometry.from_subject(params.height_m, params.mass_kg, '7link'))

    def rigid(self) -> StepProblem:
        """The 7-link (rigid foot = locked toe) problem for the same subject."""
        if self._rigid is None:
            from dataclasses import replace
            p7 = Anthropometry.from_subject(self.params.height_m, self.params.mass_kg, '7link')
            self._rigid = StepProblem(p7, replace(self.options, toe='actuated'))
        return self._rigid

    def solve(self, k: float | None, kind: str, seed: StepSolution | None):
        """k [N m/rad] (None: free, inf: locked = 7-link); seed: warm start (None:
        interpolation guess)."""
        if k is not None and math.isinf(k):
            return self._solve_locked(kind, seed)
        pb = self.pb
        # a primal-dual warm start only from another spring's solution (from the actuated
        # reference the seed is far from this optimum and the small-barrier solver crawls)
        near = seed is not None and seed.toe_model == 'passive'
        pb.fix_stiffness(k)
        if seed is None:
            pb.interpolation_guess()
        else:
            pb.warm_start(seed.traj, seed.params, dual=near)
        traj, stats = pb.solve(self._heartbeat(k, kind))
        return self._report(pb, traj, stats, k, kind)

    def _heartbeat(self, k, kind):
        """IPOPT callback: a progress line when a solve has run HEARTBEAT_S since the last."""
        import time
        last = [time.monotonic()]
        ks = 'free' if k is None else f'{nm_per_deg_label(k * DEG)} Nm/deg'

        def beat(it, cost, inf):
            now = time.monotonic()
            if now - last[0] >= HEARTBEAT_S:
                last[0] = now
                self.log(f'    ... k {ks} {kind}: iteration {it}, cost {cost:.4f}, '
                         f'infeasibility {inf:.1e}')
        return beat

    def _solve_locked(self, kind: str, seed: StepSolution | None):
        pb = self.rigid()
        if seed is None:
            pb.interpolation_guess()
        else:
            pb.warm_start(seed.traj, seed.params)
        traj, stats = pb.solve(self._heartbeat(math.inf, kind))
        return self._report(pb, traj, stats, math.inf, kind)

    def _report(self, pb, traj, stats, k, kind):
        sol = StepSolution.from_problem(pb, traj, stats)
        st = Start(kind, stats['cost'], stats['success'], bool(sol.verified),
                   stats['iterations'], stats['solve_time_s'])
        ks = 'free' if k is None else f'{nm_per_deg_label(k * DEG)} Nm/deg'
        kk = '' if k is not None or traj.stiffness is None else \
            f' -> k {traj.stiffness[0] * DEG:.3f} Nm/deg'
        self.log(f'  k {ks:<14} {kind:<18} {stats["status"]:<26} {stats["iterations"]:4d} it '
                 f'{stats["solve_time_s"]:6.1f} s  cost {stats["cost"]:.4f}{kk}  '
                 f'{verification_note(sol.verification)[1]}')
        return st, sol


def solve_task(run: Runner, task: tuple, chain_seed) -> list:
    """One independent piece of the curve: ('chain', kind, ks) solves ks in order, each
    warm from the last converged one (a start need not be physical, only the result is
    judged: a chain cut back to its first seed whenever a point fails the check would repeat
    the reference start's solves); ('starts', kind, ks) solves each k from the reference
    (or cold); ('locked', kinds) the 7-link locked toe; ('free', kind, seed) k free from
    a grid point's solution (k None); ('seeded', kind, [(k, seed)]) each k from its own
    seed. Returns [(k, Start, StepSolution)]."""
    out = []
    if task[0] == 'chain':
        seed = chain_seed
        for k in task[2]:
            st, sol = run.solve(k, task[1], seed)
            out.append((k, st, sol))
            if st.converged:
                seed = sol
    elif task[0] == 'free':
        st, sol = run.solve(None, task[1], task[2])
        out.append((None, st, sol))
    elif task[0] == 'seeded':
        for k, seed in task[2]:
            st, sol = run.solve(k, task[1], seed)
            out.append((k, st, sol))
    elif task[0] == 'starts':
        for k in task[2]:
            st, sol = run.solve(k, task[1], run.ref if task[1] == 'reference' else None)
            out.append((k, st, sol))
    else:
        for kind in task[1]:
            st, sol = run.solve(math.inf, kind, load_reference('7link')
                                if kind == 'reference' else None)
            out.append((math.inf, st, sol))
    return out


_PROCESS_RUNNERS: dict = {}


def process_runner(params: Anthropometry, options: SolveOptions, log: Log) -> Runner:
    """This process's Runner for ``options``, built once (its solvers kept between tasks),
    set to the body ``params`` and logging to ``log``."""
    key = repr(options)
    run = _PROCESS_RUNNERS.get(key)
    if run is None:
        run = _PROCESS_RUNNERS[key] = Runner(params, options, log)
    elif (run.params.height_m, run.params.mass_kg) != (params.height_m, params.mass_kg):
        run.set_subject(params)
    run.log = log
    return run


def pool_task(args) -> list:
    """A task in a pool process (see :func:`process_runner`). Log lines go to this
    process's stdout, after ``prefix`` (e.g. the subject)."""
    params, options, task, chain_seed, prefix = args
    log = (lambda s: print(f'{prefix}{s.strip()}' if prefix else s, flush=True))
    return solve_task(process_runner(params, options, log), task, chain_seed)
