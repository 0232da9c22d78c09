"""ForcePlate and MarkerFrame messages as rows of CDR bytes: their layouts, and numpy encoding.

A lab recording repeats one message layout: a plate's frame_id and name, a mocap system's
marker names do not change, so every serialized message has the same length and its numbers
sit at the same byte offsets. :func:`plate_layout` / :func:`marker_layout` find those offsets
in one message (ROS 2 CDR: little-endian, 4-byte encapsulation header, alignment counted from
the end of that header); the encoders here write whole columns of an ``(n, length)`` uint8
array at once, and :mod:`.cdr_columns` reads them back.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_HEADER = 4                                     # CDR encapsulation header
_LE = (0, 1)                                    # CDR_LE representation identifier


def _align(o: int, n: int) -> int:
    return _HEADER + ((o - _HEADER + n - 1) // n) * n


def _u32(b: bytes, o: int) -> int:
    return int.from_bytes(b[o:o + 4], 'little')


def _string_end(b: bytes, o: int) -> int:
    """Offset after a CDR string starting at (4-aligned) ``o``."""
    return o + 4 + _u32(b, o)


@dataclass(frozen=True)
class PlateLayout:
    length: int
    name: str
    values: int                # offset of force xyz, moment xyz, CoP xyz, free moment (f8)


@dataclass(frozen=True)
class MarkerLayout:
    length: int
    frame_number: int          # offset of the uint64
    names: tuple[int, int]     # byte range of the name sequence and the positions count
    marker_names: tuple[str, ...]
    positions: int             # offset of the first f8 of the Point sequence


def _header_end(b: bytes) -> int:
    if len(b) < 16 or tuple(b[:2]) != _LE:
        raise ValueError('not a little-endian CDR message')
    return _string_end(b, 12)                  # after stamp (8 bytes) and frame_id


def plate_layout(msg) -> PlateLayout:
    """Offsets of a serialized toe_msgs/msg/ForcePlate."""
    msg = bytes(msg)
    o = _align(_header_end(msg), 4)
    name = msg[o + 4:o + 4 + _u32(msg, o)].rstrip(b'\0').decode()
    o = _align(_string_end(msg, o), 8)
    if o + 80 != len(msg):
        raise ValueError(f'ForcePlate of {len(msg)} bytes, expected {o + 80}')
    return PlateLayout(len(msg), name, o)


def marker_layout(msg) -> MarkerLayout:
    """Offsets of a serialized toe_msgs/msg/MarkerFrame."""
    msg = bytes(msg)
    fn = _align(_header_end(msg), 8)
    o = _align(fn + 8, 4)
    start, count = o, _u32(msg, o)
    o += 4
    names = []
    for _ in range(count):
        o = _align(o, 4)
        names.append(msg[o + 4:o + 4 + _u32(msg, o)].rstrip(b'\0').decode())
        o = _string_end(msg, o)
    o = _align(o, 4)
    if _u32(msg, o) != count:
        raise ValueError('MarkerFrame with a different number of names and positions')
    names_end = o + 4
    o = _align(names_end, 8)
    if o + 24 * count != len(msg):
        raise ValueError(f'MarkerFrame of {len(msg)} bytes, expected {o + 24 * count}')
    return MarkerLayout(len(msg), fn, (start, names_end), tuple(names), o)


def fields_view(rows: np.ndarray, **offsets) -> np.ndarray:
    """Zero-copy structured view of ``(n, length)`` rows whose last axis is contiguous;
    ``offsets``: name -> (offset, dtype)."""
    if rows.strides[-1] != 1:
        rows = np.ascontiguousarray(rows)
    dt = np.dtype({'names': list(offsets), 'formats': [f for _, f in offsets.values()],
                   'offsets': [o for o, _ in offsets.values()], 'itemsize': rows.shape[1]})
    return rows.view(dt).reshape(len(rows))


STAMP_FIELDS = {'sec': (4, '<i4'), 'nsec': (8, '<u4')}   # header.stamp: offset, dtype


def _put_stamps(rows: np.ndarray, t: np.ndarray) -> None:
    ns = np.round(np.asarray(t, float) * 1e9).astype(np.int64)
    f = fields_view(rows, **STAMP_FIELDS)
    f['sec'], f['nsec'] = np.divmod(ns, 1_000_000_000)


def _tile(template, n: int) -> np.ndarray:
    """n C-contiguous copies of one serialized message (so :func:`fields_view` writes into it)."""
    return np.tile(np.frombuffer(bytes(template), np.uint8), (n, 1))


def encode_plates(template: bytes, t, force, moment, cop, free) -> np.ndarray:
    """Rows of ForcePlate messages: ``template`` (one serialized message of the plate) with
    stamps and values replaced."""
    lay = plate_layout(template)
    n = len(t)
    rows = _tile(template, n)
    _put_stamps(rows, t)
    fields_view(rows, v=(lay.values, ('<f8', 10)))['v'] = np.concatenate(
        [force, moment, cop, np.reshape(free, (n, 1))], axis=1)
    return rows


def encode_markers(template: bytes, t, frame, positions) -> np.ndarray:
    """Rows of MarkerFrame messages from one serialized frame with the same marker names."""
    lay = marker_layout(template)
    n = len(t)
    rows = _tile(template, n)
    _put_stamps(rows, t)
    m = len(lay.marker_names)
    f = fields_view(rows, frame=(lay.frame_number, '<u8'), pos=(lay.positions, ('<f8', (m, 3))))
    f['frame'], f['pos'] = frame, np.reshape(positions, (n, m, 3))
    return rows
