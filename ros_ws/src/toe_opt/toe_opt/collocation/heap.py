"""The C heap of a solver process: keep freed memory for the next IPOPT iteration (glibc).

MUMPS allocates its factorisation workspace (tens of MB) at every IPOPT iteration and frees it
afterwards. glibc's default then returns the top of the heap to the kernel (trim threshold
128 kB), and the next iteration faults the same pages in again, zero-filled: system time inside
the linear solver. With a large trim threshold and a 256 MiB top pad the pages stay with the
process. Measured with ``scripts/bench_optimizer.py`` (2-core AMD EPYC): the 1.70 m / 65 kg
solve from the built-in guess, 24 iterations, went from a median of 2.1-2.2 s to 1.8-1.9 s,
with the same iterates. The process keeps its peak heap until it exits.

A user's own ``MALLOC_*`` / ``GLIBC_TUNABLES`` settings win, ``TOETUNE_HEAP=default`` keeps
glibc's defaults, and anything other than glibc is left alone.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import os

M_TRIM_THRESHOLD = -1        # mallopt parameter numbers, <malloc.h>
M_TOP_PAD = -2
TRIM_THRESHOLD_B = 2 ** 31 - 1
TOP_PAD_B = 256 * 2 ** 20

_applied: bool | None = None


def keep_freed_memory() -> bool:
    """Apply the settings once per process; True when they are in force."""
    global _applied
    if _applied is not None:
        return _applied
    _applied = False
    user = any(k.startswith('MALLOC_') for k in os.environ) or 'GLIBC_TUNABLES' in os.environ
    if user or os.environ.get('TOETUNE_HEAP', '') == 'default':
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6')
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False                                   # not glibc
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    _applied = bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_B)) and \
        bool(mallopt(M_TOP_PAD, TOP_PAD_B))
    return _applied
