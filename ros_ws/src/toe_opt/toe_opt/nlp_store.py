"""On-disk store of the step NLP's derivative functions, so a new process skips their set-up.

Building the IPOPT solver is dominated by the symbolic Hessian of the Lagrangian and the
constraint Jacobian (tens of seconds for the 9-link model). These are plain CasADi Functions,
so they are serialised (``Function.serialize``, zlib-compressed: the text form packs well,
~8x) once per NLP structure and loaded by later
processes, which then pass them to ``nlpsol`` as ``hess_lag`` / ``jac_g`` / ``grad_f``.

An entry's key hashes the structure key (model, overridden parameters, every option), the
NLP's sizes, the CasADi version and the source of every module that shapes the NLP, so a
change to any of them gives a new entry and old ones are never used. Entries are written
through a temporary file and a rename; an unreadable entry is ignored (and rebuilt).
Location: ``$TOETUNE_NLP_CACHE``, else ``$XDG_CACHE_HOME/toetune/nlp``, else
``~/.cache/toetune/nlp``; ``TOETUNE_NLP_CACHE=off`` disables the store. An entry is tens of
MB (9-link, 11 points: ~80 MB); beyond ``MAX_BYTES`` in all, the least recently used entries
are deleted.
"""
from __future__ import annotations

import hashlib
import os
import tempfile
import zlib

import casadi as ca

FUNCTIONS = (('hess_lag', 'nlp_hess_l'), ('jac_g', 'nlp_jac_g'), ('grad_f', 'nlp_grad_f'))
_SOURCES = ('walker.py', 'transcription.py', 'gait_domains.py', 'hermite_simpson.py',
            'anthropometry.py')
_HERE = os.path.dirname(os.path.abspath(__file__))
MAX_BYTES = 2 * 1024 ** 3


def store_directory() -> str | None:
    env = os.environ.get('TOETUNE_NLP_CACHE')
    if env == 'off':
        return None
    if env:
        return env
    base = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
    return os.path.join(base, 'toetune', 'nlp')


def entry_key(structure_key, nx: int, ng: int, expand: bool) -> str:
    h = hashlib.sha256()
    h.update(repr((structure_key, nx, ng, expand, ca.__version__)).encode())
    for name in _SOURCES:
        with open(os.path.join(_HERE, name), 'rb') as f:
            h.update(f.read())
    return h.hexdigest()[:20]


def load(key: str) -> dict | None:
    """nlpsol options {hess_lag, jac_g, grad_f} from the store, or None."""
    d = store_directory()
    if d is None:
        return None
    out = {}
    for opt, name in FUNCTIONS:
        path = os.path.join(d, f'{key}.{name}.casadi.z')
        if not os.path.exists(path):
            return None
        try:
            with open(path, 'rb') as f:
                out[opt] = ca.Function.deserialize(zlib.decompress(f.read()).decode())
        except (OSError, RuntimeError, zlib.error, UnicodeDecodeError):
            return None                            # damaged entry: rebuild it
    return out


def save(key: str, solver: ca.Function) -> None:
    """Store the derivative functions of a built ``nlpsol``; failures are not fatal."""
    d = store_directory()
    if d is None:
        return
    try:
        os.makedirs(d, exist_ok=True)
        for _, name in FUNCTIONS:
            path = os.path.join(d, f'{key}.{name}.casadi.z')
            blob = zlib.compress(solver.get_function(name).serialize().encode(), 1)
            fd, tmp = tempfile.mkstemp(dir=d, suffix='.tmp')
            with os.fdopen(fd, 'wb') as f:
                f.write(blob)
            os.replace(tmp, path)
        _prune(d)
    except (OSError, RuntimeError):
        pass


def _prune(d: str) -> None:
    """Delete the least recently used entries while the store exceeds MAX_BYTES."""
    entries: dict[str, list] = {}
    for name in os.listdir(d):
        if name.endswith('.casadi.z'):
            path = os.path.join(d, name)
            st = os.stat(path)
            e = entries.setdefault(name.split('.', 1)[0], [0, 0.0, []])
            e[0] += st.st_size
            e[1] = max(e[1], st.st_atime, st.st_mtime)
            e[2].append(path)
    total = sum(e[0] for e in entries.values())
    for _, (size, _, paths) in sorted(entries.items(), key=lambda kv: kv[1][1]):
        if total <= MAX_BYTES:
            break
        for path in paths:
            os.remove(path)
        total -= size
