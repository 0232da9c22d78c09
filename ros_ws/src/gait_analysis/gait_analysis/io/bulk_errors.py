"""What the bulk readers (:mod:`.bulk_read`, :mod:`.mcap_rows`) return and raise."""
from __future__ import annotations

import numpy as np

Blocks = list[np.ndarray]       # (n, length) uint8 rows of serialized messages, per block


class BulkReadError(RuntimeError):
    """A storage file that cannot be read in bulk (the caller reads it message by message)."""
