"""A solver process: runs step optimisations one after another, off the caller's process.

The optimizer node starts one :class:`SolveWorker`; IPOPT then never holds the node's GIL, so
services keep answering during a solve. The process keeps its StepProblems (and CasADi's
cached IPOPT solvers) between jobs: only the first job of a model/mesh pays the set-up.

Messages from the worker (tuples on ``events``): ``('started', job_id)``, ``('progress',
job_id, iteration, cost, infeasibility)``, ``('done', job_id, json_path, summary,
passive_json_path or None)``,
``('failed', job_id, status, summary)``, ``('cancelled', job_id)``, ``('error', job_id, text)``.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import queue
import signal
import traceback
from dataclasses import asdict, dataclass, field, replace


@dataclass
class SolveJob:
    job_id: int
    key: str                      # cache key the solution is stored under
    model: str
    height_m: float
    mass_kg: float
    options: dict = field(default_factory=dict)      # SolveOptions fields
    warm_from: str | None = None  # JSON path of a solution to warm-start from
    prepare_only: bool = False    # just build the solvers (pre-warm)
    passive_key: str | None = None  # also solve the free-k passive spring (k*), cache it here
    speed_m_s: float | None = None  # speed-matched options: the mean walking speed [m/s]


PASSIVE_WALL_S = 60.0          # per k* start in the node's worker
WORKER_NICENESS = 10           # added to the solver process's nice value


def _run(jobs, events, cancel_id, cache_dir: str):
    # Ctrl-C reaches the whole process group: the node stops this worker itself (a None
    # job, or terminate), so the worker ignores SIGINT instead of printing a traceback
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # the solve is background work: on a loaded machine the node's services, its executor
    # and a prosthesis controller on the same cores come first (a service call once waited
    # 0.58 s for the CPU while IPOPT ran at equal priority)
    try:
        os.nice(WORKER_NICENESS)
    except OSError:                                          # not permitted: run as is
        pass
    # imported here: the parent process need not load casadi
    from .model.anthropometry import Anthropometry
    from .errors import ToeOptError
    from .solutions.reference import (builtin_guess, load_reference, sequence_reference,
                                      start_from)
    from .tuning.speed_ramp import solve_along_ramp
    from .solutions.solution import StepSolution
    from .solutions.solution_cache import SolutionCache
    from .collocation.transcription import SolveOptions, StepProblem

    cache = SolutionCache(cache_dir)
    problems: dict = {}

    def problem(params, opts):
        pkey = (params.model, repr(opts))
        pb = problems.get(pkey)
        if pb is None:
            pb = problems[pkey] = StepProblem(params, opts)
        pb.set_subject(params)
        return pb

    def solve_from(pb, job, params, seed, progress):
        """Solve ``pb`` from ``seed`` (None: the built-in guess). A speed-matched job walks
        a speed ramp from the seed's own speed, warm-starting each step from the last."""
        if not pb.opt.speed_matched:
            if seed is not None:
                start_from(pb, seed)
            else:
                builtin_guess(pb)
            return pb.solve(progress)
        if seed is None:
            seed = sequence_reference(params.model, pb.opt.toe, pb.opt.sequence) or \
                load_reference(params.model)
        return solve_along_ramp(pb, seed, job.speed_m_s, progress,
                                lambda: cancel_id.value == job.job_id)

    def passive_optimum(job, params, opts, seed, progress):
        """Free-k passive spring (k*), warm from the shipped passive reference (scaled to the
        subject: a few iterations); only if that fails, from the job's own solution (another
        toe model: a cold start, up to PASSIVE_WALL_S). A speed-matched job starts from its
        own solution (same speed and sequence). Cached under job.passive_key."""
        pb = problem(params, replace(opts, toe='passive', max_wall_time_s=PASSIVE_WALL_S))
        pb.fix_stiffness(None)
        ref = sequence_reference(params.model, 'passive', opts.sequence)
        order = (seed, ref) if opts.speed_matched else (ref, seed)
        for src in [r for r in order if r is not None]:
            if opts.speed_matched:
                pb.match_speed(job.speed_m_s)
                start_from(pb, src, dual=False)
                traj, stats = pb.solve(progress)
            else:
                traj, stats = solve_from(pb, job, params, src, progress)
            if cancel_id.value == job.job_id:
                return None
            sol = StepSolution.from_problem(pb, traj, stats)
            if stats['success'] and sol.verified:
                return cache.store(job.passive_key, sol, pb.walker)
        return None
    while True:
        job = jobs.get()
        if job is None:
            return
        try:
            params = Anthropometry.from_subject(job.height_m, job.mass_kg, job.model)
            opts = SolveOptions(**job.options)
            pb = problem(params, opts)
            if job.prepare_only:
                pb.prepare(False)
                pb.prepare(True)
                events.put(('prepared', job.job_id))
                continue
            events.put(('started', job.job_id))
            warm = None
            if job.warm_from:
                try:
                    warm = StepSolution.load(job.warm_from)
                except ToeOptError:
                    warm = None
            if warm is not None and (warm.model != job.model or not warm.stats['success']):
                warm = None                          # not a start for this job

            def progress(it, cost, inf, _id=job.job_id):
                events.put(('progress', _id, it, cost, inf))
                return cancel_id.value == _id

            traj, stats = solve_from(pb, job, params, warm, progress)
            if cancel_id.value == job.job_id:
                events.put(('cancelled', job.job_id))
                continue
            sol = StepSolution.from_problem(pb, traj, stats)
            summary = sol.summary(pb.walker)
            if stats['success']:
                path = cache.store(job.key, sol, pb.walker)
                passive = None
                if job.passive_key:
                    passive = passive_optimum(job, params, opts, sol, progress)
                    if cancel_id.value == job.job_id:
                        events.put(('cancelled', job.job_id))
                        continue
                events.put(('done', job.job_id, path, summary, passive))
            else:
                events.put(('failed', job.job_id, stats['status'], summary))
        except Exception:                                    # noqa: BLE001 - report, go on
            events.put(('error', job.job_id, traceback.format_exc(limit=3)))


class SolveWorker:
    """Owns the solver process and its queues."""

    def __init__(self, cache_dir: str):
        ctx = mp.get_context('spawn')        # never fork a process that runs ROS threads
        self.jobs = ctx.Queue()
        self.events = ctx.Queue()
        self.cancel_id = ctx.Value('q', -1)
        self.process = ctx.Process(target=_run, name='toe_opt-solver', daemon=True,
                                   args=(self.jobs, self.events, self.cancel_id, cache_dir))
        self.process.start()

    def submit(self, job: SolveJob) -> None:
        self.jobs.put(job)

    def cancel(self, job_id: int) -> None:
        self.cancel_id.value = job_id

    def poll(self, timeout: float = 0.1):
        """Next event or None."""
        try:
            return self.events.get(timeout=timeout)
        except queue.Empty:
            return None

    def alive(self) -> bool:
        return self.process.is_alive()

    def stop(self) -> None:
        try:
            self.jobs.put(None)
            self.process.join(timeout=2.0)
        finally:
            if self.process.is_alive():
                self.process.kill()


def job_options(options) -> dict:
    """SolveOptions -> plain dict for a job."""
    return asdict(options)
