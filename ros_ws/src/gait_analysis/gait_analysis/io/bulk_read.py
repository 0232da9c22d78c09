"""Whole topics out of rosbag2 storage files without a Python call per message.

- sqlite3: one scan per range of message ids concatenates each wanted topic's blobs inside
  SQLite (``group_concat ... FILTER``) and counts them; ranges run on two threads
  (SQLite releases the GIL while it scans). A rowid range is visited in id order, i.e. in
  the order the recorder stored the messages.
- mcap: the summary's chunk indexes and each chunk's message indexes give the offset of
  every message; numpy gathers the message bytes from the memory-mapped file (uncompressed
  chunks) or from the decompressed chunk (zstd, lz4).

Each topic comes back as a list of ``(n, length)`` uint8 blocks of serialized messages, in
storage order, when all its messages have one length; ``None`` when they do not. (sqlite3
checks only that the concatenation divides into n equal rows: a caller must verify each
row's layout, as :mod:`cdr_rows` does, to rule out lengths that differ but add up.) Files that
cannot be read this way (no summary or message index, an unknown compression, a damaged
file) raise :class:`BulkReadError`: the caller then reads message by message with rosbags.
"""
from __future__ import annotations

import mmap
import sqlite3
import struct
import zlib
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

Blocks = list[np.ndarray]


class BulkReadError(RuntimeError):
    pass


def read_fixed(paths: list[str], storage: str, topics: list[str]) -> dict[str, Blocks | None]:
    """Messages of ``topics`` in the storage files of one bag (``storage``: 'sqlite3' or
    'mcap'); topics absent from the files get an empty list."""
    read = {'sqlite3': _sqlite_file, 'mcap': _mcap_file}.get(storage)
    if read is None:
        raise BulkReadError(f'no bulk reader for storage {storage!r}')
    out: dict[str, Blocks | None] = {t: [] for t in topics}
    for path in paths:
        for topic, blocks in read(str(path), topics).items():
            if blocks is None or out[topic] is None:
                out[topic] = None
            else:
                out[topic] += blocks
    for topic, blocks in out.items():
        if blocks and len({b.shape[1] for b in blocks}) > 1:
            out[topic] = None
    return out


# ---------------------------------------------------------------------------- sqlite3
_ROWS_PER_SCAN = 1 << 18


def _sqlite_file(path: str, topics: list[str]) -> dict[str, Blocks | None]:
    uri = f'file:{path}?mode=ro'
    try:
        con = sqlite3.connect(uri, uri=True)
        ids = {name: int(i) for i, name in con.execute('SELECT id, name FROM topics')}
        first, last = con.execute('SELECT min(id), max(id) FROM messages').fetchone()
        con.close()
    except sqlite3.Error as exc:
        raise BulkReadError(f'{path}: {exc}') from exc
    wanted = [(t, ids[t]) for t in topics if t in ids]
    out: dict[str, Blocks | None] = {t: [] for t in topics}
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
            if len(blob) % n:
                out[topic] = None                     # certainly not one length
                continue
            out[topic].append(np.frombuffer(blob, np.uint8).reshape(n, len(blob) // n))
    return out


# ---------------------------------------------------------------------------- mcap
_MAGIC = b'\x89MCAP0\r\n'
_OP_FOOTER, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_MESSAGE_INDEX, _OP_CHUNK_INDEX = \
    0x02, 0x04, 0x05, 0x06, 0x07, 0x08
_MESSAGE_HEAD = 1 + 8 + 2 + 4 + 8 + 8          # op, length, channel, sequence, two times


def _decompressor(name: str):
    if name == '':
        return None
    if name == 'zstd':
        try:
            from compression import zstd                  # Python >= 3.14
        except ImportError:
            from backports import zstd
        return zstd.decompress
    if name == 'lz4':
        from lz4.frame import decompress
        return decompress
    raise BulkReadError(f'unknown mcap chunk compression {name!r}')


class _Cursor:
    """Little-endian fields of an MCAP record."""

    def __init__(self, mm, pos: int):
        self.mm, self.pos = mm, pos

    def take(self, fmt: str):
        v = struct.unpack_from('<' + fmt, self.mm, self.pos)
        self.pos += struct.calcsize('<' + fmt)
        return v if len(v) > 1 else v[0]

    def string(self) -> str:
        n = self.take('I')
        s = bytes(self.mm[self.pos:self.pos + n]).decode()
        self.pos += n
        return s


def _summary(mm) -> tuple[dict[int, str], list[dict]]:
    """Channels {id: topic} and chunk indexes of an MCAP file, from its summary section."""
    size = len(mm)
    if size < 2 * len(_MAGIC) + 29 or mm[:8] != _MAGIC or mm[size - 8:] != _MAGIC:
        raise BulkReadError('not an MCAP file (or truncated)')
    foot = _Cursor(mm, size - 8 - 29)
    if foot.take('B') != _OP_FOOTER:
        raise BulkReadError('MCAP footer missing')
    foot.take('Q')
    summary_start = foot.take('Q')
    if not summary_start:
        raise BulkReadError('MCAP file without a summary section')
    channels, chunks = {}, []
    cur = _Cursor(mm, summary_start)
    while cur.pos < size - 8 - 29:
        op, length = cur.take('BQ')
        end = cur.pos + length
        if op == _OP_CHANNEL:
            cid = cur.take('H')
            cur.take('H')
            channels[cid] = cur.string()
        elif op == _OP_CHUNK_INDEX:
            _t0, _t1, start, _length = cur.take('QQQQ')
            nbytes = cur.take('I')
            offsets = dict(struct.iter_unpack('<HQ', mm[cur.pos:cur.pos + nbytes]))
            cur.pos += nbytes
            index_length = cur.take('Q')
            chunks.append({'start': start, 'index': offsets, 'index_length': index_length,
                           'compression': cur.string()})
        cur.pos = end
    return channels, sorted(chunks, key=lambda c: c['start'])


def _message_offsets(mm, pos: int) -> np.ndarray:
    """Offsets (within the chunk's records) listed by the MessageIndex record at ``pos``."""
    cur = _Cursor(mm, pos)
    if cur.take('B') != _OP_MESSAGE_INDEX:
        raise BulkReadError(f'no MCAP message index at byte {pos}')
    cur.take('QH')
    nbytes = cur.take('I')
    pairs = np.frombuffer(mm, '<u8', nbytes // 8, cur.pos).reshape(-1, 2)
    return pairs[:, 1].astype(np.int64)


def _gather(buf: np.ndarray, at: np.ndarray) -> np.ndarray | None:
    """(n, length) data of the message records at byte offsets ``at`` of ``buf``, or None
    when they do not all have one length."""
    if not len(at):
        return np.empty((0, 0), np.uint8)
    if at.max() + _MESSAGE_HEAD > len(buf) or not (buf[at] == _OP_MESSAGE).all():
        raise BulkReadError('MCAP message index points outside message records')
    lengths = np.ascontiguousarray(sliding_window_view(buf, 8)[at + 1]).view('<u8').ravel()
    if (lengths != lengths[0]).any():
        return None
    n = int(lengths[0]) - (_MESSAGE_HEAD - 9)
    if at.max() + _MESSAGE_HEAD + n > len(buf):
        raise BulkReadError('MCAP message runs past the end of its chunk')
    return sliding_window_view(buf, n)[at + _MESSAGE_HEAD] if n else \
        np.empty((len(at), 0), np.uint8)


def _mcap_file(path: str, topics: list[str]) -> dict[str, Blocks | None]:
    with open(path, 'rb') as f:
        try:
            mm = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        except ValueError as exc:                          # empty file
            raise BulkReadError(f'{path}: {exc}') from exc
    try:
        return _mcap_topics(mm, topics)
    except (struct.error, UnicodeDecodeError, IndexError, KeyError) as exc:
        raise BulkReadError(f'{path}: damaged MCAP ({exc})') from exc
    finally:
        try:
            mm.close()
        except BufferError:                                # a view still alive: GC closes
            pass


def _mcap_topics(mm, topics: list[str]) -> dict[str, Blocks | None]:
    channels, chunks = _summary(mm)
    whole = np.frombuffer(mm, np.uint8)
    want = {cid: t for cid, t in channels.items() if t in topics}
    out: dict[str, Blocks | None] = {t: [] for t in topics}
    # offsets into the file of uncompressed chunks: gathered at once (after any compressed
    # chunks, for a file that mixes both; callers order by stamp)
    direct: dict[str, list[np.ndarray]] = {t: [] for t in topics}
    for ch in chunks:
        cids = [c for c in ch['index'] if c in want]
        if not cids:
            continue
        if not ch['index_length']:
            raise BulkReadError('MCAP chunk without message indexes')
        cur = _Cursor(mm, ch['start'])
        if cur.take('B') != _OP_CHUNK:
            raise BulkReadError(f'no MCAP chunk at byte {ch["start"]}')
        *_, size, crc = cur.take('QQQQI')                 # length, times, size, crc
        compression = cur.string()
        nbytes = cur.take('Q')
        base = cur.pos
        unpack = _decompressor(compression)
        if crc:                      # damaged bytes must not be read as data (CRC of the
            raw = bytes(mm[base:base + nbytes])          # uncompressed records)
            plain = raw if unpack is None else unpack(raw)
            if len(plain) != size or zlib.crc32(plain) != crc:
                raise BulkReadError(f'MCAP chunk at byte {ch["start"]} fails its checksum')
        by_topic: dict[str, list[np.ndarray]] = {}
        for cid in cids:
            by_topic.setdefault(want[cid], []).append(_message_offsets(mm, ch['index'][cid]))
        if unpack is None:
            for topic, offs in by_topic.items():
                direct[topic].append(np.sort(np.concatenate(offs)) + base)
            continue
        buf = np.frombuffer(unpack(bytes(mm[base:base + nbytes])), np.uint8)
        for topic, offs in by_topic.items():
            if out[topic] is None:
                continue
            rows = _gather(buf, np.sort(np.concatenate(offs)))
            out[topic] = None if rows is None else out[topic] + [rows]
    todo = [t for t, offs in direct.items() if offs and out[t] is not None]
    with ThreadPoolExecutor(max_workers=2) as pool:     # numpy copies without the GIL
        gathered = list(pool.map(lambda t: _gather(whole, np.concatenate(direct[t])), todo))
    for topic, rows in zip(todo, gathered):
        out[topic] = None if rows is None else out[topic] + [rows]
    del whole
    return out
