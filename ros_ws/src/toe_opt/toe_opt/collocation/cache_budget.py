"""A size budget for the solver cache (:mod:`.solver_cache`, :mod:`.compiled_derivatives`).

Every NLP structure (model, body overrides, every transcription option) is an entry of some
30-40 MB of derivative Functions plus about 12 MB of compiled C, so a lab trying variants
fills a disk. When an entry is added and the folder holds more than
``$TOETUNE_SOLVER_CACHE_MAX_MB`` (default 4096; ``0``: no limit), the entries used longest
ago go first, whole (the ``.casadi`` file with its compiled folder, log and notes), until it
fits. Last use is the ``.casadi`` file's modification time, renewed at every load. The entry
just written and any entry with a compile running (its lock) are kept. A process that still
has a deleted entry loaded keeps working: Linux frees the files when it lets them go.
"""
from __future__ import annotations

import contextlib
import os
import re
import shutil

DEFAULT_MAX_MB = 4096
_ENTRY = re.compile(r'^step-([0-9a-f]+)(\.casadi|-c-.*)$')


def max_bytes() -> int:
    """The budget [bytes]; 0 means no limit (also for a value that is not a number)."""
    try:
        mb = float(os.environ.get('TOETUNE_SOLVER_CACHE_MAX_MB', DEFAULT_MAX_MB))
    except ValueError:
        return 0
    return int(mb * 1e6) if mb > 0 else 0


def touch(path: str | None) -> None:
    """Mark an entry file as used now."""
    if path:
        with contextlib.suppress(OSError):
            os.utime(path)


def _size(path: str) -> int:
    if os.path.isdir(path):
        return sum(os.path.getsize(os.path.join(path, f)) for f in os.listdir(path))
    return os.path.getsize(path)


def enforce(directory: str | None, keep: str, limit: int | None = None) -> list[str]:
    """Delete the least recently used entries of ``directory`` (never ``keep`` nor one
    being compiled) until it holds at most ``limit`` bytes (default :func:`max_bytes`).
    Returns the entry keys deleted."""
    limit = max_bytes() if limit is None else limit
    if not directory or limit <= 0 or not os.path.isdir(directory):
        return []
    groups: dict[str, list[str]] = {}
    for name in os.listdir(directory):
        m = _ENTRY.match(name)
        if m:
            groups.setdefault(m.group(1), []).append(os.path.join(directory, name))
    sizes, used = {}, {}
    for key, paths in groups.items():
        try:
            sizes[key] = sum(_size(p) for p in paths)
            main = os.path.join(directory, f'step-{key}.casadi')
            used[key] = os.path.getmtime(main) if os.path.exists(main) else 0.0
        except OSError:                      # another process is deleting it
            sizes[key], used[key] = 0, 0.0
    total = sum(sizes.values())
    gone = []
    for key in sorted(groups, key=lambda k: used[k]):
        if total <= limit:
            break
        if key == keep or any(p.endswith('.lock') for p in groups[key]):
            continue
        for p in groups[key]:
            if os.path.isdir(p):
                shutil.rmtree(p, ignore_errors=True)
            else:
                with contextlib.suppress(OSError):
                    os.unlink(p)
        total -= sizes[key]
        gone.append(key)
    return gone
