"""What the bulk readers (:mod:`.bulk_read`, :mod:`.mcap_rows`) raise."""
from __future__ import annotations


class BulkReadError(RuntimeError):
    """A storage file that cannot be read in bulk (the caller reads it message by message)."""
