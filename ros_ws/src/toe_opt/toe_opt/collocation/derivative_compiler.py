"""The compiler process of :mod:`.compiled_derivatives`: generates C for the cached derivative
Functions of one NLP structure, compiles it and renames the finished folder into place.

``python -m toe_opt.collocation.derivative_compiler CACHE_DIR ENTRY`` (started detached by
:func:`.compiled_derivatives.start_build`, which holds the lock until this ends). Writes
``<folder>.failed`` with the compiler's message when it fails (not retried), and removes the
lock either way.
"""
from __future__ import annotations

import contextlib
import json
import os
import shutil
import subprocess
import sys
import time

import casadi as ca

from .cache_budget import enforce as enforce_budget
from .compiled_derivatives import COMPILED, FLAGS, FORMAT, sha256_of, compiler, library_dir
from .solver_cache import NAMES, SolverCache


def build(directory: str, entry: str) -> float:
    """Generate and compile the libraries of ``entry`` (the compiler process's job);
    returns the seconds it took. Raises on any failure (the caller notes it)."""
    t0 = time.perf_counter()
    cc = compiler()
    if cc is None:
        raise RuntimeError('no C compiler (or TOETUNE_COMPILE=off)')
    path = SolverCache(directory).path(entry)
    with open(path, 'rb') as f:
        fns = dict(zip(NAMES, ca.StringDeserializer(f.read().decode('ascii')).unpack()))
    lib = library_dir(directory, entry, cc)
    tmp = f'{lib}.tmp-{os.getpid()}'
    shutil.rmtree(tmp, ignore_errors=True)
    os.makedirs(tmp)
    try:
        sums = {}
        for name in COMPILED:
            gen = ca.CodeGenerator(f'{name}.c', {'with_header': False})
            gen.add(fns[name])
            gen.generate(tmp + os.sep)
            src, so = os.path.join(tmp, f'{name}.c'), os.path.join(tmp, f'{name}.so')
            r = subprocess.run([*cc, *FLAGS, src, '-o', so, '-lm'], capture_output=True,
                               text=True)
            if r.returncode != 0:
                raise RuntimeError(f'{" ".join(cc)} failed on {name}.c: '
                                   f'{(r.stderr or r.stdout).strip()[-400:]}')
            os.unlink(src)
            sums[name] = sha256_of(so)
        seconds = time.perf_counter() - t0
        with open(os.path.join(tmp, 'manifest.json'), 'w') as f:
            json.dump({'format': FORMAT, 'compiler': cc, 'flags': list(FLAGS),
                       'casadi': ca.__version__, 'seconds': round(seconds, 1),
                       'sha256': sums}, f, indent=1)
            f.flush()
            os.fsync(f.fileno())
        try:
            os.rename(tmp, lib)
        except OSError:
            if not os.path.isdir(lib):
                raise
            shutil.rmtree(tmp, ignore_errors=True)   # another compiler finished first
        return seconds
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print('usage: python -m toe_opt.collocation.derivative_compiler CACHE_DIR ENTRY',
              file=sys.stderr)
        return 2
    directory, entry = args
    cc = compiler()
    lib = library_dir(directory, entry, cc) if cc else None
    try:
        seconds = build(directory, entry)
        print(f'compiled derivatives of {entry} in {seconds:.1f} s', flush=True)
        enforce_budget(directory, entry)
        return 0
    except Exception as e:                 # noqa: BLE001 - noted, not retried
        if lib is not None:
            with contextlib.suppress(OSError):
                with open(lib + '.failed', 'w') as f:
                    f.write(f'{type(e).__name__}: {e}\n')
        print(f'error: compiling derivatives of {entry}: {e}', file=sys.stderr)
        return 1
    finally:
        if lib is not None:
            with contextlib.suppress(OSError):
                os.unlink(lib + '.lock')


if __name__ == '__main__':
    sys.exit(main())
