"""Whole topics out of rosbag2 storage files without a Python call per message.

- sqlite3: one scan per range of message ids concatenates each wanted topic's blobs inside
  SQLite (``group_concat ... FILTER``) and counts them; ranges run on two threads
  (SQLite releases the GIL while it scans). A rowid range is visited in id order, i.e. in
  the order the recorder stored the messages.
- mcap (:mod:`.mcap_rows`): the summary's chunk indexes and each chunk's message indexes
  give the offset of every message; numpy gathers the message bytes from the memory-mapped
  file (uncompressed chunks) or from the decompressed chunk (zstd, lz4).

Each topic comes back as :class:`.message_rows.Rows` (its serialized messages, in storage
order) when all its messages have one length; ``None`` when they do not. (sqlite3 checks
only that the concatenation divides into n equal rows: a caller must verify each row's
layout, as :mod:`cdr_columns` does, to rule out lengths that differ but add up.) Files that
cannot be read this way (no summary or message index, an unknown compression, a damaged
file) raise :class:`BulkReadError`: the caller then reads message by message with rosbags.
"""
from __future__ import annotations

import sqlite3
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .bulk_errors import BulkReadError
from .mcap_rows import mcap_file
from .message_rows import Rows, extend_or_none

__all__ = ['BulkReadError', 'Rows', 'read_fixed']


def read_fixed(paths: list[str], storage: str, topics: list[str]) -> dict[str, Rows | None]:
    """Messages of ``topics`` in the storage files of one bag (``storage``: 'sqlite3' or
    'mcap'); topics absent from the files get empty Rows."""
    read = {'sqlite3': _sqlite_file, 'mcap': mcap_file}.get(storage)
    if read is None:
        raise BulkReadError(f'no bulk reader for storage {storage!r}')
    out: dict[str, Rows | None] = {t: Rows(0) for t in topics}
    for path in paths:
        for topic, rows in read(str(path), topics).items():
            extend_or_none(out, topic, rows)
    return out


# ---------------------------------------------------------------------------- sqlite3
_ROWS_PER_SCAN = 1 << 18


def _sqlite_file(path: str, topics: list[str]) -> dict[str, Rows | None]:
    uri = f'file:{path}?mode=ro'
    try:
        con = sqlite3.connect(uri, uri=True)
        ids = {name: int(i) for i, name in con.execute('SELECT id, name FROM topics')}
        first, last = con.execute('SELECT min(id), max(id) FROM messages').fetchone()
        con.close()
    except sqlite3.Error as exc:
        raise BulkReadError(f'{path}: {exc}') from exc
    wanted = [(t, ids[t]) for t in topics if t in ids]
    out: dict[str, Rows | None] = {t: Rows(0) for t in topics}
    if not wanted or first is None:
        return out
    cols = ', '.join(
        f"CAST(group_concat(data, '') FILTER (WHERE topic_id = {i}) AS BLOB), "
        f'count(*) FILTER (WHERE topic_id = {i})' for _, i in wanted)
    query = f'SELECT {cols} FROM messages WHERE id >= ? AND id < ?'

    def scan(lo: int, hi: int) -> list:
        """Result rows for ids [lo, hi): one, or more when a blob exceeds SQLite's limit."""
        c = sqlite3.connect(uri, uri=True)
        c.execute('PRAGMA mmap_size = 1073741824')       # read pages without copies
        try:
            return [c.execute(query, (lo, hi)).fetchone()]
        except sqlite3.DataError:                   # string or blob too big: halve
            if hi - lo < 2:
                raise
        finally:
            c.close()
        mid = (lo + hi) // 2
        return scan(lo, mid) + scan(mid, hi)

    ranges = [(lo, min(lo + _ROWS_PER_SCAN, last + 1))
              for lo in range(first, last + 1, _ROWS_PER_SCAN)]
    try:
        with ThreadPoolExecutor(max_workers=2) as pool:
            results = [row for rows in pool.map(lambda r: scan(*r), ranges) for row in rows]
    except sqlite3.Error as exc:
        raise BulkReadError(f'{path}: {exc}') from exc
    for row in results:
        for k, (topic, _) in enumerate(wanted):
            blob, n = row[2 * k:2 * k + 2]
            if out[topic] is None or not n:
                continue
            extend_or_none(out, topic, None if len(blob) % n else   # certainly not one length
                           Rows.of_array(np.frombuffer(blob, np.uint8).reshape(n, len(blob) // n)))
    return out
