"""What the bulk readers (:mod:`.bulk_read`, :mod:`.mcap_rows`) return per topic:
:class:`Rows`, its n serialized messages, all of one byte length, in storage order, left
where they lie. Each part is either an ``(n, length)`` uint8 array (a SQLite scan's
concatenated blobs) or a 1-D uint8 buffer with the byte offset of each message in it (the
memory-mapped MCAP file, a decompressed chunk). A decoder reads them through
:meth:`Rows.blocks`, a few thousand rows at a time, so only the fields it keeps are ever
copied into fresh memory.
"""
from __future__ import annotations

from collections.abc import Iterator
from typing import NamedTuple

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from .bulk_errors import BulkReadError

BLOCK_BYTES = 1 << 21            # rows per block: about this many bytes (cache-sized),
MIN_BLOCK_ROWS = 64              # but at least this many rows


class RowsDiffer(ValueError):
    """Rows read in blocks turned out not to be all of one length (a record head differs)."""


class Rows:
    """Serialized messages of one byte length ``length``, read in blocks of rows."""

    def __init__(self, length: int):
        self.length = length
        # (data, starts or None, head bytes before each row, the fixed bytes of that head)
        self._parts: list[tuple[np.ndarray, np.ndarray | None, int, bytes]] = []

    @classmethod
    def of_array(cls, rows: np.ndarray) -> Rows:
        """Rows held in an ``(n, length)`` uint8 array."""
        out = cls(int(rows.shape[1]))
        out._add(np.ascontiguousarray(rows), None, 0, b'')
        return out

    @classmethod
    def at_offsets(cls, buf: np.ndarray, starts: np.ndarray, length: int, head: int = 0,
                   fixed: bytes = b'') -> Rows:
        """Rows of ``length`` bytes in 1-D uint8 ``buf``, each after a record head of
        ``head`` bytes at byte offset ``starts``; every head must begin with ``fixed`` (the
        record type and length: checked block by block, :class:`RowsDiffer` when one does
        not). Bounds checked here; nothing copied."""
        starts = np.asarray(starts, np.int64)
        if len(starts) and (starts.min() < 0 or starts.max() + head + length > len(buf)):
            raise BulkReadError('message offsets outside the buffer')
        out = cls(length)
        out._add(buf, starts, head, bytes(fixed))
        return out

    def _add(self, data, starts, head: int, fixed: bytes) -> None:
        if (len(starts) if starts is not None else len(data)):
            self._parts.append((data, starts, head, fixed))

    def extend(self, other: Rows) -> bool:
        """Append ``other``'s rows; False (nothing appended) when their lengths differ."""
        if other and self and other.length != self.length:
            return False
        if not self:
            self.length = other.length
        self._parts += other._parts
        return True

    def __len__(self) -> int:
        return sum(len(s) if s is not None else len(d) for d, s, _, _ in self._parts)

    def __bool__(self) -> bool:
        return bool(self._parts)

    def row(self, i: int) -> bytes:
        """Row ``i`` (negative counts from the end) as bytes."""
        n = len(self)
        i = i + n if i < 0 else i
        if not 0 <= i < n:
            raise IndexError(i)
        for data, starts, head, _ in self._parts:
            k = len(starts) if starts is not None else len(data)
            if i < k:
                if starts is None:
                    return data[i].tobytes()
                at = int(starts[i]) + head
                return data[at:at + self.length].tobytes()
            i -= k
        raise IndexError(i)                                   # pragma: no cover

    def spans(self, rows: int | None = None) -> list[Span]:
        """The blocks of about :data:`BLOCK_BYTES` (or ``rows`` rows) that cover all rows in
        order; each is read by :meth:`block`, independently (any order, any thread)."""
        size = rows or max(MIN_BLOCK_ROWS, BLOCK_BYTES // max(self.length, 1))
        out, done = [], 0
        for p, (data, starts, _, _) in enumerate(self._parts):
            k = len(starts) if starts is not None else len(data)
            out += [Span(done + s, p, s, min(s + size, k)) for s in range(0, k, size)]
            done += k
        return out

    def block(self, span: Span) -> np.ndarray:
        """The ``(k, length)`` uint8 rows of ``span``: a view of an array part; gathered,
        head included, into a new small block from an offsets part (the rows are then
        strided, each row contiguous). Raises :class:`RowsDiffer` when a head is unlike
        the part's fixed bytes."""
        data, starts, head, fixed = self._parts[span.part]
        if starts is None:
            return data[span.start:span.stop]
        at = starts[span.start:span.stop]
        width = head + self.length
        if not width:
            return np.empty((len(at), 0), np.uint8)
        block = sliding_window_view(data, width)[at]
        if fixed and not (block[:, :len(fixed)] == np.frombuffer(fixed, np.uint8)).all():
            raise RowsDiffer('message records of another length')
        return block[:, head:]

    def blocks(self, rows: int | None = None) -> Iterator[tuple[int, np.ndarray]]:
        """``(first row, block)`` over all rows in order (:meth:`spans`, :meth:`block`)."""
        for span in self.spans(rows):
            yield span.first, self.block(span)


def extend_or_none(out: dict, topic: str, rows: Rows | None) -> None:
    """Add ``rows`` to ``out[topic]``; the topic becomes None (not one length) when
    ``rows`` is None or of another length. A topic already None stays None."""
    if out[topic] is not None and (rows is None or not out[topic].extend(rows)):
        out[topic] = None


class Span(NamedTuple):
    """A block of rows: the first row's index in all rows; its part and range in the part."""
    first: int
    part: int
    start: int
    stop: int
