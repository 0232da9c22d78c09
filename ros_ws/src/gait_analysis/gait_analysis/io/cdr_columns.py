"""ForcePlate and MarkerFrame rows (:class:`.message_rows.Rows`) decoded into arrays with numpy.

The rows are read a block at a time (a few thousand rows): each block is checked for the
bytes that make the first row's layout (:mod:`.cdr_rows`: encapsulation, frame_id, plate or
marker names) and its numbers are copied into the result arrays in the same pass, while it
is in cache. Blocks are independent, so two threads can share one topic's. Rows that do not
fit (another length, other marker names) make the result ``None``, and the caller falls
back to the per-message deserializer. Stamps [s], positions [m], forces [N], moments [N m].
"""
from __future__ import annotations

import numpy as np

from .cdr_rows import (STAMP_FIELDS, MarkerLayout, PlateLayout, fields_view, marker_layout,
                       plate_layout)
from .message_rows import Rows, RowsDiffer, Span


class _SameBytes:
    """Whether every row of a block has ``first``'s bytes in ``spans`` (encapsulation,
    frame_id, names: what makes the layout; a row of another layout fails this). One pass
    over the rows as 8-byte words, the bytes outside the spans (stamps) masked out."""

    def __init__(self, first: bytes, *spans: tuple[int, int]):
        self.spans = spans
        self.first = np.frombuffer(first, np.uint8)
        end = max(b for _, b in spans)
        self.width = 8 * ((end + 7) // 8)
        if self.width <= len(first):
            mask = np.zeros(self.width, np.uint8)
            for a, b in spans:
                mask[a:b] = 0xFF
            self.mask = mask.view('<u8')
            self.ref = self.first[:self.width].view('<u8') & self.mask

    def __call__(self, rows: np.ndarray) -> bool:
        if self.width > rows.shape[1]:
            return all(bool((rows[:, a:b] == self.first[a:b]).all()) for a, b in self.spans)
        w = rows[:, :self.width].view('<u8')
        diff = np.bitwise_and(w, self.mask)
        np.bitwise_xor(diff, self.ref, out=diff)
        return not bool(diff.any())


def _stamps_into(f: np.ndarray, out: np.ndarray) -> None:
    """header.stamp of each row of structured view ``f`` [s] into ``out``."""
    np.multiply(f['nsec'], 1e-9, out=out)
    out += f['sec']


def _rows(rows: Rows | np.ndarray) -> Rows:
    return rows if isinstance(rows, Rows) else Rows.of_array(np.asarray(rows, np.uint8))


class Columns:
    """One topic's rows decoded into new arrays, block by block. The blocks are
    independent (:meth:`decode` in any order, on any thread); :meth:`result` is None when
    a row did not share the first row's layout."""

    def __init__(self, rows: Rows, same: _SameBytes):
        self.rows, self._same, self.ok = rows, same, True

    def spans(self) -> list[Span]:
        return self.rows.spans()

    def decode(self, span: Span) -> None:
        if not self.ok:
            return
        try:
            block = self.rows.block(span)
        except RowsDiffer:
            block = None
        if block is None or not self._same(block):
            self.ok = False
            return
        self._fill(span.first, block)

    def _fill(self, first: int, block: np.ndarray) -> None:
        raise NotImplementedError

    def _result(self):
        raise NotImplementedError

    def result(self):
        return self._result() if self.ok else None

    def run(self):
        """Every block here, in order; the result."""
        for span in self.spans():
            self.decode(span)
        return self.result()


class _PlateColumns(Columns):
    def __init__(self, rows: Rows, lay: PlateLayout, first: bytes):
        super().__init__(rows, _SameBytes(first, (0, 4), (12, lay.values)))
        self.lay = lay
        self.t, self.v = np.empty(len(rows)), np.empty((len(rows), 10))

    def _fill(self, first, block):
        f = fields_view(block, **STAMP_FIELDS, v=(self.lay.values, ('<f8', 10)))
        _stamps_into(f, self.t[first:first + len(block)])
        self.v[first:first + len(block)] = f['v']

    def _result(self):
        v = self.v
        return self.lay.name, self.t, v[:, 0:3], v[:, 3:6], v[:, 6:9], v[:, 9]


class _MarkerColumns(Columns):
    def __init__(self, rows: Rows, lay: MarkerLayout, first: bytes):
        super().__init__(rows, _SameBytes(first, (0, 4), (12, lay.frame_number), lay.names))
        self.lay, n, m = lay, len(rows), len(lay.marker_names)
        self.t, self.frame, self.pos = np.empty(n), np.empty(n, np.int64), np.empty((n, m, 3))

    def _fill(self, first, block):
        f = fields_view(block, **STAMP_FIELDS, frame=(self.lay.frame_number, '<u8'),
                    pos=(self.lay.positions, ('<f8', (len(self.lay.marker_names), 3))))
        e = first + len(block)
        _stamps_into(f, self.t[first:e])
        self.frame[first:e] = f['frame']
        self.pos[first:e] = f['pos']

    def _result(self):
        return list(self.lay.marker_names), self.t, self.frame, self.pos


def _columns(rows: Rows | np.ndarray, layout_of, kind) -> Columns | None:
    rows = _rows(rows)
    first = rows.row(0)
    lay = layout_of(first)
    return kind(rows, lay, first) if rows.length == lay.length else None


def plate_columns(rows: Rows | np.ndarray) -> Columns | None:
    """The decoding of ForcePlate rows (None when the first row's layout has another
    length); its result as :func:`decode_plates` gives it."""
    return _columns(rows, plate_layout, _PlateColumns)


def marker_columns(rows: Rows | np.ndarray) -> Columns | None:
    """The decoding of MarkerFrame rows (None when the first row's layout has another
    length); its result as :func:`decode_markers` gives it."""
    return _columns(rows, marker_layout, _MarkerColumns)


def decode_plates(rows: Rows | np.ndarray):
    """(name, t, force, moment, cop, free_moment) of ForcePlate rows (:class:`Rows` or an
    ``(n, length)`` uint8 array), or None when the rows do not share the first row's
    layout. Only the stamps and values are copied, block by block, into new arrays."""
    cols = plate_columns(rows)
    return None if cols is None else cols.run()


def decode_markers(rows: Rows | np.ndarray):
    """(names, t, frame, positions (n, m, 3)) of MarkerFrame rows (:class:`Rows` or an
    ``(n, length)`` uint8 array), or None when the rows do not all carry the first row's
    marker names. Only stamps, frame numbers and positions are copied into new arrays."""
    cols = marker_columns(rows)
    return None if cols is None else cols.run()
