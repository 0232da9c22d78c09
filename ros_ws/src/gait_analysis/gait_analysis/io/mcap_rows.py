"""Whole topics out of an MCAP storage file: the summary's chunk indexes and each chunk's
message indexes give the offset of every message, in the memory-mapped file (uncompressed
chunks) or in the decompressed chunk (zstd, lz4). The messages stay there: each topic is a
:class:`.message_rows.Rows` of offsets. Errors as :mod:`.bulk_read` describes them. (MCAP
format: https://mcap.dev/spec.)
"""
from __future__ import annotations

import mmap
import struct
import zlib

import numpy as np

from .bulk_errors import BulkReadError
from .message_rows import Rows, extend_or_none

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


def summary(mm) -> tuple[dict[int, str], list[dict]]:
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
    return np.frombuffer(mm, '<u8', nbytes // 8, cur.pos)[1::2]     # (log time, offset)


def _rows_at(buf: np.ndarray, at: np.ndarray) -> Rows | None:
    """The data of the message records at byte offsets ``at`` of ``buf`` (left in ``buf``),
    or None when they are seen here not to have one length. The rest of the records' heads
    (type, length) are checked as the rows are read (:class:`.message_rows.Rows`)."""
    if not len(at):
        return Rows(0)
    first = int(at[0])
    if at.min() < 0 or at.max() + 9 > len(buf) or buf[first] != _OP_MESSAGE:
        raise BulkReadError('MCAP message index points outside message records')
    fixed = buf[first:first + 9].tobytes()                # the record's type and length
    n = int.from_bytes(fixed[1:], 'little') - (_MESSAGE_HEAD - 9)
    if n < 0:
        raise BulkReadError(f'MCAP message record at byte {first} too short')
    late = at[at + _MESSAGE_HEAD + n > len(buf)]          # would run past the buffer
    if len(late):
        if any(buf[int(p):int(p) + 9].tobytes() != fixed for p in late):
            return None
        raise BulkReadError('MCAP message runs past the end of its chunk')
    return Rows.at_offsets(buf, at, n, head=_MESSAGE_HEAD, fixed=fixed)


def mcap_file(path: str, topics: list[str]) -> dict[str, Rows | None]:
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


def _mcap_topics(mm, topics: list[str]) -> dict[str, Rows | None]:
    channels, chunks = summary(mm)
    whole = np.frombuffer(mm, np.uint8)
    want = {cid: t for cid, t in channels.items() if t in topics}
    out: dict[str, Rows | None] = {t: Rows(0) for t in topics}
    # offsets into the file of uncompressed chunks: one Rows part per topic (after any
    # compressed chunks, for a file that mixes both; callers order by stamp)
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
        try:
            plain = None if unpack is None else unpack(bytes(mm[base:base + nbytes]))
        except Exception as exc:       # noqa: BLE001 - each codec has its own error types
            raise BulkReadError(f'MCAP chunk at byte {ch["start"]} cannot be decompressed '
                                f'({exc})') from exc
        if crc:                      # damaged bytes must not be read as data (CRC of the
            raw = memoryview(mm)[base:base + nbytes] if plain is None else plain  # records)
            ok = len(raw) == size and zlib.crc32(raw) == crc
            del raw                                      # (the mapping closes without views)
            if not ok:
                raise BulkReadError(f'MCAP chunk at byte {ch["start"]} fails its checksum')
        by_topic: dict[str, list[np.ndarray]] = {}
        for cid in cids:
            by_topic.setdefault(want[cid], []).append(_message_offsets(mm, ch['index'][cid]))
        if unpack is None:
            for topic, offs in by_topic.items():
                direct[topic].append((offs[0] if len(offs) == 1 else np.concatenate(offs))
                                     + np.uint64(base))
            continue
        buf = np.frombuffer(plain, np.uint8)
        for topic, offs in by_topic.items():
            at = np.sort(np.concatenate(offs)).astype(np.int64)
            extend_or_none(out, topic, _rows_at(buf, at))
    for topic, offs in direct.items():
        if offs:
            at = np.concatenate(offs).astype(np.int64)
            if len(at) > 1 and not (at[1:] > at[:-1]).all():
                at.sort()         # file order (the chunks do not overlap; an index may list
            extend_or_none(out, topic, _rows_at(whole, at))   # its channels' apart)
    return out

