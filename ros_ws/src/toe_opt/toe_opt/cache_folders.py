"""Where ToeTune keeps its caches: ``$<ENV>`` if set (``off``, ``0`` or ``none`` disables the
cache), else ``$XDG_CACHE_HOME/toetune/<name>`` (``~/.cache/toetune/<name>``)."""
from __future__ import annotations

import os


def cache_folder(env_var: str, name: str) -> str | None:
    """The folder of the cache ``name``, or None when ``env_var`` disables it."""
    env = os.environ.get(env_var)
    if env:
        return None if env.lower() in ('off', '0', 'none') else os.path.expanduser(env)
    base = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
    return os.path.join(base, 'toetune', name)
