"""On-disk cache of the step NLP's derivative Functions (:mod:`toe_opt.collocation.nlp_derivatives`).

Building the derivatives takes seconds (CSE and differentiation of every point and interval
Function); loading their CasADi serialisation takes a fraction of that. An entry is keyed by

- the NLP's structure (model, overridden body parameters, every transcription option),
- a hash of the source of every module that defines the NLP, and the CasADi version,

so a code or option change makes a new entry. An entry is never trusted: after loading, its
``nlp`` Function is evaluated at two fixed points and compared with the freshly built NLP's
own (f, g); an unreadable or disagreeing entry is rebuilt and replaced (written atomically).

Where: ``$TOETUNE_SOLVER_CACHE`` if set (``off`` disables the cache), else
``$XDG_CACHE_HOME/toetune/solvers`` (``~/.cache/toetune/solvers``).
"""
from __future__ import annotations

import hashlib
import os

import casadi as ca
import numpy as np

from ..cache_folders import cache_folder
from ..atomic_file import atomic_write

FORMAT = 1
NAMES = ('nlp', 'grad_f', 'jac_g', 'hess_lag')
# modules whose source defines the NLP and its derivatives (below the toe_opt package)
_SOURCES = ('model/anthropometry', 'model/gait_domains', 'model/toe_models', 'model/walker',
            'collocation/hermite_simpson', 'collocation/effort', 'collocation/excitation',
            'collocation/nlp_derivatives', 'collocation/mesh_functions',
            'collocation/nlp_parameters', 'collocation/options', 'collocation/transcription',
            'collocation/domain_events', 'collocation/swing_clearance',
            'collocation/solver_cache')


def cache_dir() -> str | None:
    """The cache folder, or None when disabled (``TOETUNE_SOLVER_CACHE=off``)."""
    return cache_folder('TOETUNE_SOLVER_CACHE', 'solvers')


def _source_hash() -> str:
    h = hashlib.sha256()
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    for name in _SOURCES:
        with open(os.path.join(here, f'{name}.py'), 'rb') as f:
            h.update(f.read())
    return h.hexdigest()


def entry_key(structure: tuple) -> str:
    doc = repr((FORMAT, ca.__version__, _source_hash(), structure)).encode()
    return hashlib.sha256(doc).hexdigest()[:24]


def _probe_points(nx: int, p_nominal: np.ndarray):
    rng = np.random.default_rng(20261216)
    return [(rng.uniform(-0.5, 0.5, nx), p_nominal * (1 + 0.05 * k)) for k in (0, 1)]


def fingerprint_matches(loaded: ca.Function, reference: ca.Function,
                        p_nominal: np.ndarray) -> bool:
    """Do two (x, p) -> (f, g) Functions agree at two fixed points (1e-9 relative)?"""
    if (loaded.nnz_in(0), loaded.nnz_in(1), loaded.nnz_out(1)) != \
            (reference.nnz_in(0), reference.nnz_in(1), reference.nnz_out(1)):
        return False
    for x, p in _probe_points(reference.nnz_in(0), p_nominal):
        a = np.concatenate([v.full().ravel() for v in loaded(x, p)])
        b = np.concatenate([v.full().ravel() for v in reference(x, p)])
        if not (np.all(np.isfinite(a)) and
                np.allclose(a, b, rtol=1e-9, atol=1e-9 * max(1.0, np.max(np.abs(b))))):
            return False
    return True


class SolverCache:
    """Load or store the derivative Functions of one NLP structure."""

    def __init__(self, directory: str | None = None):
        self.directory = directory if directory is not None else cache_dir()

    def path(self, key: str) -> str | None:
        return None if self.directory is None else os.path.join(self.directory,
                                                                 f'step-{key}.casadi')

    def load(self, key: str, reference: ca.Function, p_nominal) -> dict | None:
        """The cached Functions, or None when missing, unreadable or not this NLP."""
        path = self.path(key)
        if path is None or not os.path.exists(path):
            return None
        try:
            with open(path, 'rb') as f:
                data = f.read().decode('ascii')
            fns = ca.StringDeserializer(data).unpack()
            out = dict(zip(NAMES, fns))
            if len(fns) != len(NAMES) or not all(isinstance(v, ca.Function) for v in fns):
                return None
            if not fingerprint_matches(out['nlp'], reference, p_nominal):
                return None
            return out
        except Exception:                   # noqa: BLE001 - a damaged entry is rebuilt
            return None

    def store(self, key: str, fns: dict) -> None:
        path = self.path(key)
        if path is None:
            return
        s = ca.StringSerializer()
        s.pack([fns[n] for n in NAMES])
        data = s.encode().encode('ascii')
        try:
            atomic_write(path, lambda f: f.write(data))
        except OSError:                      # a read-only cache: build every time
            pass
