"""Error types of toe_opt; CLIs and nodes catch them at the boundary (one line, no traceback)."""
from __future__ import annotations


class ToeOptError(Exception):
    """Base class of every toe_opt error."""


class SolutionFileError(ToeOptError):
    """A solution file is missing, unreadable or inconsistent."""


class VerificationError(ToeOptError):
    """A solution cannot be verified at all (wrong model, non-finite arrays)."""


class SpringCatalogueError(ToeOptError):
    """The spring catalogue YAML is unreadable or malformed."""
