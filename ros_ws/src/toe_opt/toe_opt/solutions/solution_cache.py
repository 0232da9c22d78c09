"""On-disk cache of solved steps, keyed by a hash of everything that changes the answer.

Each entry is ``<key>.json`` + ``<key>.npz`` written atomically by :meth:`StepSolution.save`
(temporary file + rename), so a crash never leaves a half-written entry under a valid name.
"""
from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict

from ..model.anthropometry import Anthropometry
from ..errors import SolutionFileError
from ..atomic_file import atomic_write_text
from .solution import StepSolution
from ..collocation.transcription import SolveOptions

# Bump when the transcription changes so that old cached answers are not served.
FORMULATION_VERSION = 5

# Options that change how IPOPT reports, not which optimum it returns.
_NOT_IN_KEY = ('print_level', 'max_iter', 'max_wall_time_s', 'derivatives')


def solution_key(params: Anthropometry, options: SolveOptions,
                 speed_m_s: float | None = None) -> str:
    """Hex key (16 chars) of a subject's parameters, the solve options and, for a
    speed-matched solve, the walking speed [m/s]."""
    opts = {k: v for k, v in asdict(options).items() if k not in _NOT_IN_KEY}
    if not opts.get('domain_points'):
        opts.pop('domain_points', None)      # the uniform mesh: keys made before the option
    doc = {'v': FORMULATION_VERSION, 'params': params.to_dict(), 'options': opts}
    if speed_m_s is not None:
        doc['speed_m_s'] = round(float(speed_m_s), 6)
    blob = json.dumps(doc, sort_keys=True, default=list).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


class SolutionCache:
    def __init__(self, directory: str):
        self.directory = os.path.abspath(os.path.expanduser(directory))
        os.makedirs(self.directory, exist_ok=True)

    def path(self, key: str) -> str:
        return os.path.join(self.directory, f'{key}.json')

    def __contains__(self, key: str) -> bool:
        return os.path.exists(self.path(key)) and os.path.exists(self.path(key)[:-5] + '.npz')

    def load(self, key: str) -> StepSolution | None:
        """The cached solution, or None if absent or unreadable (a corrupt entry is moved
        aside as ``<key>.json.corrupt`` so it is not retried)."""
        if key not in self:
            return None
        try:
            return StepSolution.load(self.path(key))
        except SolutionFileError as exc:
            os.replace(self.path(key), self.path(key) + '.corrupt')
            npz = self.path(key)[:-5] + '.npz'
            if os.path.exists(npz):
                os.replace(npz, npz + '.corrupt')
            raise CacheCorrupt(f'cache entry {key} unreadable ({exc}); moved aside') from exc

    def store(self, key: str, sol: StepSolution, walker) -> str:
        sol.save(self.path(key), walker)
        return self.path(key)


class CacheCorrupt(RuntimeError):
    pass


def write_json_atomic(path: str, doc) -> None:
    """JSON to ``path`` via a temporary file and a rename (NaN written as null)."""
    def clean(o):
        if isinstance(o, float) and o != o:
            return None
        if isinstance(o, dict):
            return {k: clean(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [clean(v) for v in o]
        return o
    atomic_write_text(path, json.dumps(clean(doc), indent=1))
