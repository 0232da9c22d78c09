"""JSON output of results: NaN/inf become ``null`` (JSON has no NaN), written atomically."""
from __future__ import annotations

import json
import math

from toe_opt.atomic_file import atomic_write_text


def json_safe(obj):
    """Copy of ``obj`` (dicts, lists, tuples, scalars) with non-finite floats as ``None``."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    return obj


def write_text(path: str, text: str) -> None:
    """Write ``text`` to ``path`` atomically, never through a planted name or symlink
    (:func:`toe_opt.atomic_file.atomic_write_text`)."""
    atomic_write_text(path, text)


def write_json(path: str, obj) -> None:
    """Write ``json_safe(obj)`` to ``path`` atomically."""
    write_text(path, json.dumps(json_safe(obj), indent=1))
