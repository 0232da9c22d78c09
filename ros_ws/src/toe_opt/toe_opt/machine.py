"""The machine a figure was measured on, for labelling speed figures: the CPU model name,
and how fast it runs interpreted code at the moment."""
from __future__ import annotations

import platform


def cpu_name() -> str:
    """The CPU model (``/proc/cpuinfo``'s ``model name``), else ``platform.processor()``."""
    try:
        with open('/proc/cpuinfo') as f:
            for line in f:
                if line.startswith('model name'):
                    return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or 'unknown CPU'


def python_loop_ms(repeat: int = 3) -> float:
    """Milliseconds of a fixed pure-Python loop (1e6 multiply-adds), best of ``repeat``: how
    fast this machine runs interpreted code right now. A shared VM drifts by half or more
    within an hour; a figure printed beside it can be compared with one measured at
    another time."""
    import time
    best = float('inf')
    for _ in range(repeat):
        t0 = time.perf_counter()
        s = 0
        for i in range(1_000_000):
            s += i * i
        best = min(best, time.perf_counter() - t0)
    return 1e3 * best
