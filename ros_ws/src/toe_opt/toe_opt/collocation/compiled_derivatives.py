"""The step NLP's derivative Functions as compiled C, built in the background.

IPOPT evaluates ``grad_f``, ``jac_g`` and ``hess_lag`` (:mod:`.nlp_derivatives`) at every
iteration; interpreted by CasADi's virtual machine they took about a quarter of an iteration
on the 9-link walker (2.0 of 7.3 s of a spring-curve solve). The first process that meets an
NLP structure whose derivatives are in the disk cache (:mod:`.solver_cache`) but not yet
compiled starts a detached compiler process (:mod:`.derivative_compiler`): it generates C
for the three Functions from the cached entry, compiles each with the system C compiler
(``$CC``, else ``cc`` or ``gcc``; ``-O0``: inside IPOPT 4-7 % slower per iteration than
``-O1`` here, at a fifth of the compile time) and renames the finished folder into place,
``step-<entry>-c-<compiler key>/`` with a manifest of the libraries' SHA-256 (a folder
rename: another process sees all of it or none). Until then the process keeps solving with
the interpreted Functions and switches at its next solve once the libraries exist (the same
operations in the same order, so IPOPT takes the same path).

Never trusted: a process checks each library against the manifest and its outputs at two
fixed points against the interpreted Function; a damaged or disagreeing folder is deleted
(and compiled again). A failed compile leaves a ``.failed`` note with the compiler's message
and is not retried for that entry and compiler. ``TOETUNE_COMPILE=off`` (or ``0``/``none``):
interpreted only, nothing started.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import subprocess
import sys
import time

import casadi as ca
import numpy as np

FORMAT = 1
COMPILED = ('grad_f', 'jac_g', 'hess_lag')     # nlp (f, g) stays interpreted: IPOPT's
# final multipliers need its derivatives, which an external Function does not have
FLAGS = ('-O0', '-fPIC', '-shared', '-ffp-contract=off')
STALE_LOCK_S = 1800.0             # a lock older than this, or of a dead process, is taken over
AGREE_RTOL = 1e-12

_COMPILER_KEY: dict = {}


def compiler() -> list[str] | None:
    """The C compiler command, or None (disabled by ``TOETUNE_COMPILE`` or none found)."""
    if os.environ.get('TOETUNE_COMPILE', '').lower() in ('off', '0', 'none'):
        return None
    cc = os.environ.get('CC', '').split()
    if cc and shutil.which(cc[0]):
        return cc
    for name in ('cc', 'gcc'):
        if shutil.which(name):
            return [name]
    return None


def compiler_key(cc: list[str]) -> str:
    """A short hash of the compiler's identity, the flags and the CasADi version."""
    k = ' '.join(cc)
    if k not in _COMPILER_KEY:
        try:
            ident = subprocess.run([*cc, '--version'], capture_output=True, text=True,
                                   timeout=30).stdout.splitlines()[:1]
            machine = subprocess.run([*cc, '-dumpmachine'], capture_output=True, text=True,
                                     timeout=30).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            ident, machine = ['unknown'], 'unknown'
        doc = repr((FORMAT, ident, machine, FLAGS, ca.__version__)).encode()
        _COMPILER_KEY[k] = hashlib.sha256(doc).hexdigest()[:12]
    return _COMPILER_KEY[k]


def library_dir(directory: str, entry: str, cc: list[str]) -> str:
    return os.path.join(directory, f'step-{entry}-c-{compiler_key(cc)}')


def sha256_of(path: str) -> str:
    h = hashlib.sha256()
    with open(path, 'rb') as f:
        for block in iter(lambda: f.read(1 << 20), b''):
            h.update(block)
    return h.hexdigest()


def _probe_args(fn: ca.Function, p_nominal: np.ndarray):
    rng = np.random.default_rng(20261224)
    for scale in (0.3, 0.6):
        args = [rng.uniform(-scale, scale, fn.nnz_in(0)), np.asarray(p_nominal, float)]
        if fn.n_in() == 4:                       # hess_lag: (x, p, lam_f, lam_g)
            args += [0.7, rng.normal(size=fn.nnz_in(3))]
        yield args


def _agree(ext: ca.Function, ref: ca.Function, p_nominal) -> bool:
    if [ext.sparsity_out(i) for i in range(ext.n_out())] != \
            [ref.sparsity_out(i) for i in range(ref.n_out())]:
        return False
    for args in _probe_args(ref, p_nominal):
        for a, b in zip(ext.call(args), ref.call(args)):
            a, b = np.asarray(ca.DM(a).nonzeros()), np.asarray(ca.DM(b).nonzeros())
            scale = max(1.0, float(np.max(np.abs(b)))) if b.size else 1.0
            if not (np.all(np.isfinite(a)) and np.all(np.abs(a - b) <= AGREE_RTOL * scale)):
                return False
    return True


def load(directory: str | None, entry: str, fns: dict, p_nominal) -> dict | None:
    """``fns`` with the compiled ``grad_f``, ``jac_g`` and ``hess_lag`` when their checked
    libraries are in the cache; None otherwise (a damaged folder is deleted)."""
    cc = compiler()
    if directory is None or cc is None:
        return None
    lib = library_dir(directory, entry, cc)
    if not os.path.isdir(lib):
        return None
    try:
        with open(os.path.join(lib, 'manifest.json')) as f:
            manifest = json.load(f)
        out = dict(fns)
        for name in COMPILED:
            path = os.path.join(lib, f'{name}.so')
            if sha256_of(path) != manifest['sha256'][name]:
                raise ValueError(f'{name}.so does not match its manifest')
            ext = ca.external(name, path)
            if not _agree(ext, fns[name], p_nominal):
                raise ValueError(f'{name}.so disagrees with the interpreted Function')
            out[name] = ext
        return out
    except Exception:                    # noqa: BLE001 - damaged: deleted, compiled again
        shutil.rmtree(lib, ignore_errors=True)
        return None


def _lock_is_live(lock: str) -> bool:
    try:
        age = time.time() - os.path.getmtime(lock)
        with open(lock) as f:
            pid = int(f.read().strip() or 0)
    except (OSError, ValueError):
        return False
    if age > STALE_LOCK_S or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    return True


def start_build(directory: str | None, entry: str) -> str:
    """Start compiling ``entry``'s derivatives in a detached process unless done, failed,
    disabled or already running. Returns what happens: 'compiled', 'compiling', 'failed'
    or 'off'."""
    cc = compiler()
    if directory is None or cc is None:
        return 'off'
    lib = library_dir(directory, entry, cc)
    if os.path.isdir(lib):
        return 'compiled'
    if os.path.exists(lib + '.failed'):
        return 'failed'
    lock = lib + '.lock'
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            break
        except FileExistsError:
            if _lock_is_live(lock):
                return 'compiling'
            with contextlib.suppress(OSError):
                os.unlink(lock)
        except OSError:                   # a read-only cache: interpreted only
            return 'off'
    else:
        return 'compiling'
    os.write(fd, str(os.getpid()).encode())          # live from the first moment
    package_parent = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(
        __file__))))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [package_parent] + [p for p in [os.environ.get('PYTHONPATH')] if p]))
    with open(lib + '.log', 'wb') as log:
        proc = subprocess.Popen(
            [sys.executable, '-m', 'toe_opt.collocation.derivative_compiler', directory, entry],
            stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT, env=env,
            start_new_session=True)
    os.ftruncate(fd, 0)
    os.pwrite(fd, str(proc.pid).encode(), 0)
    os.close(fd)
    return 'compiling'
