"""Files written atomically and safely: a new temporary file created exclusively (mkstemp)
in the target folder, filled, then renamed over the target. A crash leaves the old file or
the new one, never half of one; a name or symlink planted where the temporary file would go
is never followed (the temporary name is fresh and opened with O_EXCL)."""
from __future__ import annotations

import contextlib
import os
import tempfile
from typing import BinaryIO, Callable


def atomic_write(path: str, fill: Callable[[BinaryIO], None]) -> None:
    """Create ``path`` (or replace it) with what ``fill(file)`` writes (binary file)."""
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=d, prefix='.' + os.path.basename(path) + '.', suffix='.tmp')
    try:
        with os.fdopen(fd, 'wb') as f:
            fill(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str, text: str) -> None:
    atomic_write(path, lambda f: f.write(text.encode('utf-8')))
