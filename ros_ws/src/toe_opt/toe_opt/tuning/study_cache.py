"""On-disk cache of the model study's solves: a rerun (a new variant beside one already run, a
run that was cut short) takes every converged solve it has made before instead of solving it
again, and reaches the same points.

A solve's answer depends on its problem *and* on its start (the landscape has many local
optima), so the key hashes both: the body, every solve option but the wall-clock limit (the
mesh's points, IPOPT's iteration cap and the derivatives included), the toe stiffness
[N m/rad] and the walking speed [m/s], the whole start (every array of the seed's trajectory,
its multipliers, its domains, body and options) and the kind of start, and the source of the
modules that define the NLP, the start and the solve. Only converged solves are kept: a
wall-clock stop depends on the machine. A loaded answer is checked again by today's physics
check (:mod:`toe_opt.verification.verify`), never trusted; an unreadable entry is moved aside
and the solve made again.

Where: ``$TOETUNE_STUDY_CACHE`` (``off`` disables it), else ``$XDG_CACHE_HOME/toetune/study``
(``~/.cache/toetune/study``).
"""
from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict, fields

import casadi as ca
import numpy as np

from ..cache_folders import cache_folder
from ..model.walker import Walker
from ..solutions.solution import StepSolution
from ..solutions.solution_cache import CacheCorrupt, SolutionCache

FORMAT = 1
# the option that only cuts a solve short (a cut solve is never stored) and the log's
_NOT_IN_KEY = ('max_wall_time_s', 'print_level')
# below the toe_opt package: every module of these folders, and these modules (not the
# check's: a loaded solve is checked again by the code of the day)
_SOURCE_DIRS = ('model', 'collocation')
_SOURCE_FILES = ('solutions/solution.py', 'solutions/reference.py', 'tuning/study_sequence.py',
                 'tuning/study_cache.py')


def cache_dir() -> str | None:
    """The cache folder, or None when disabled (``TOETUNE_STUDY_CACHE=off``)."""
    return cache_folder('TOETUNE_STUDY_CACHE', 'study')


def _source_hash() -> str:
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    paths = [os.path.join(d, f) for d in _SOURCE_DIRS
             for f in sorted(os.listdir(os.path.join(here, d))) if f.endswith('.py')]
    h = hashlib.sha256()
    for rel in paths + list(_SOURCE_FILES):
        h.update(rel.encode())
        with open(os.path.join(here, rel), 'rb') as f:
            h.update(f.read())
    return h.hexdigest()


def _plain(o):
    """JSON for numpy values (a mesh's point counts can be numpy integers)."""
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f'{type(o).__name__} in a cache key')


def _hash_array(h, a) -> None:
    if a is None:
        h.update(b'none')
        return
    a = np.ascontiguousarray(a, dtype=float)
    h.update(repr(a.shape).encode())
    h.update(a.tobytes())


# a start reads the corrections only through ``x``, and a solution file does not keep them
_NOT_FINGERPRINTED = ('gamma',)


def seed_fingerprint(seed: StepSolution) -> str:
    """Hex digest of everything a start takes from ``seed`` (the same for a solution and
    for its reloaded file)."""
    h = hashlib.sha256()
    for f in fields(seed.traj):
        if f.name in _NOT_FINGERPRINTED:
            continue
        v = getattr(seed.traj, f.name)
        h.update(f.name.encode())
        for a in (v if isinstance(v, list) else [v]):
            _hash_array(h, a)
    h.update(json.dumps([seed.model, list(seed.domain_names), seed.params.to_dict(),
                         seed.options or {}], sort_keys=True, default=_plain).encode())
    return h.hexdigest()


class StudyCache:
    """Converged model-study solves in ``directory`` (:class:`SolutionCache` entries)."""

    def __init__(self, directory: str):
        self.entries = SolutionCache(directory)
        self.directory = self.entries.directory
        self._sources = _source_hash()

    def key(self, pb, stiffness_nm_per_rad: float, speed_m_s: float | None,
            seed: StepSolution, start: str) -> str:
        """Key of solving ``pb`` (a StepProblem) at the stiffness and speed from ``seed``
        with the start ``start`` (e.g. 'dual', 'nearby', 'resequenced')."""
        opts = {k: v for k, v in asdict(pb.opt).items() if k not in _NOT_IN_KEY}
        doc = {'format': FORMAT, 'casadi': ca.__version__, 'sources': self._sources,
               'params': pb.p.to_dict(), 'options': opts,
               'k': float(stiffness_nm_per_rad), 'speed': None if speed_m_s is None
               else round(float(speed_m_s), 9), 'seed': seed_fingerprint(seed),
               'start': start}
        blob = json.dumps(doc, sort_keys=True, default=_plain).encode()
        return hashlib.sha256(blob).hexdigest()[:24]

    def load(self, key: str) -> tuple[StepSolution | None, str | None]:
        """(the cached solve, checked again, or None; a note when an entry was damaged)."""
        try:
            sol = self.entries.load(key)
        except CacheCorrupt as exc:
            return None, str(exc)
        if sol is not None:
            sol.verify()
        return sol, None

    def store(self, key: str, sol: StepSolution) -> None:
        """Keep ``sol`` if it converged (written atomically)."""
        if sol.stats.get('success'):
            self.entries.store(key, sol, Walker(sol.params))
