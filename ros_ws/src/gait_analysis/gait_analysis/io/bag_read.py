"""Reading rosbag2 files (sqlite3 or mcap) of lab recordings, through ``rosbags``.

Topics: one mocap topic of toe_msgs/msg/MarkerFrame (all markers of a frame per message) and
one toe_msgs/msg/ForcePlate topic per plate. Reading returns :mod:`lab_data` arrays and a
list of warnings (out-of-order stamps, dropped frames, ...: :mod:`.bag_decode`); unreadable
input raises :class:`bag_types.BagError` with the reason. (Writing: :mod:`.bag_write`.)
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import yaml
from rosbags.rosbag2 import Reader

from . import cdr_columns
from .bulk_read import BulkReadError, read_fixed
from .bag_decode import decode_markers, decode_plate, marker_data, plate_data, stamp_of
from .lab_data import MarkerData, PlateData

from .bag_types import DEFAULT_MOCAP_TOPIC, MARKER_TYPE, PLATE_TYPE, BagError, typestore


@dataclass
class LabBag:
    markers: MarkerData | None
    plates: list[PlateData]
    warnings: list[str] = field(default_factory=list)
    topics: dict = field(default_factory=dict)         # topic -> msgtype
    complete: bool = True          # False: the storage ended early (damaged / truncated bag)


@dataclass
class _BagInfo:
    storage: str | None                 # 'sqlite3' / 'mcap'; None: no bulk read
    files: list[str]
    topics: dict                        # topic -> msgtype
    counts: dict                        # topic -> message count


def _metadata_info(path: str) -> _BagInfo | None:
    """What metadata.yaml says (None for a bare storage file or unreadable metadata: the
    rosbags reader then decides)."""
    meta = os.path.join(path, 'metadata.yaml')
    try:
        with open(meta) as f:
            info = yaml.safe_load(f)['rosbag2_bagfile_information']
        topics, counts = {}, {}
        for entry in info['topics_with_message_count']:
            name = entry['topic_metadata']['name']
            topics[name] = entry['topic_metadata']['type']
            counts[name] = int(entry['message_count'])
        files = [os.path.join(path, os.path.basename(p)) for p in info['relative_file_paths']]
        storage = info['storage_identifier']
        compressed = str(info.get('compression_mode') or '').lower() not in ('', 'none')
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError):
        return None
    if compressed or storage not in ('sqlite3', 'mcap') or \
            not all(os.path.isfile(f) for f in files):
        storage = None
    return _BagInfo(storage, files, topics, counts)


def _bulk_columns(info: _BagInfo, topics: list[str], mocap_topic: str, store) -> dict[str, tuple]:
    """Decoded arrays of every topic that can be read in bulk (one message layout); the
    first and last message of each are checked against the rosbags deserializer. The blocks
    of rows are decoded on two threads (numpy copies without the GIL)."""
    if info is None or info.storage is None:
        return {}
    try:
        found = read_fixed(info.files, info.storage, topics)
    except BulkReadError:
        return {}                        # read message by message (with its warnings)

    todo: dict[str, cdr_columns.Columns] = {}
    for topic, rows in found.items():
        if not rows:
            continue
        try:
            cols = (cdr_columns.marker_columns if topic == mocap_topic else
                    cdr_columns.plate_columns)(rows)
        except ValueError:
            cols = None
        if cols is not None:
            todo[topic] = cols
    with ThreadPoolExecutor(max_workers=2) as pool:      # every block of every topic
        list(pool.map(lambda task: task[0].decode(task[1]),
                      [(c, span) for c in todo.values() for span in c.spans()]))
    out = {}
    for topic, cols in todo.items():
        got = cols.result()
        same = _same_markers if topic == mocap_topic else _same_plate
        try:
            if got is not None and same(got, found[topic], store):
                out[topic] = got
        except ValueError:
            pass
    return out


def _same_markers(cols, rows, store) -> bool:
    names, t, frame, pos = cols
    for i in (0, len(rows) - 1):
        m = store.deserialize_cdr(rows.row(i), MARKER_TYPE)
        ref = [(p.x, p.y, p.z) for p in m.positions]
        if list(m.marker_names) != names or m.frame_number != frame[i] or \
                abs(stamp_of(m) - t[i]) > 1e-9 or not np.allclose(ref, pos[i], equal_nan=True):
            return False
    return True


def _same_plate(cols, rows, store) -> bool:
    _name, t, force, moment, cop, free = cols
    for i in (0, len(rows) - 1):
        m = store.deserialize_cdr(rows.row(i), PLATE_TYPE)
        ref = (m.force.x, m.force.y, m.force.z, m.moment.z, m.center_of_pressure.x,
               m.free_moment)
        got = (*force[i], moment[i, 2], cop[i, 0], free[i])
        if abs(stamp_of(m) - t[i]) > 1e-9 or not np.allclose(ref, got, equal_nan=True):
            return False
    return True


def _wanted(topics: dict, mocap_topic: str, plate_topics, path: str,
            warnings: list[str]) -> tuple[list[str], list[str]]:
    """(all topics to read, plate topics) of a bag with ``topics`` {name: type}; raises
    BagError for a wrong type, a missing plate topic or a bag with nothing to read."""
    if mocap_topic in topics and topics[mocap_topic] != MARKER_TYPE:
        raise BagError(f'{mocap_topic} has type {topics[mocap_topic]}, expected {MARKER_TYPE}')
    plates = list(plate_topics) if plate_topics is not None else [
        t for t, ty in topics.items() if ty == PLATE_TYPE]
    for t in plates:
        if t not in topics:
            raise BagError(f'plate topic {t} not in the bag (topics: {sorted(topics)})')
        if topics[t] != PLATE_TYPE:
            raise BagError(f'{t} has type {topics[t]}, expected {PLATE_TYPE}')
    if mocap_topic not in topics and not plates:
        raise BagError(f'no mocap topic {mocap_topic} and no ForcePlate topic in {path} '
                       f'(topics: {sorted(topics)})')
    if mocap_topic not in topics:
        warnings.append(f'no mocap topic {mocap_topic}: force-plate events only')
    return ([mocap_topic] if mocap_topic in topics else []) + plates, plates


def read_lab_bag(path: str, mocap_topic: str = DEFAULT_MOCAP_TOPIC,
                 plate_topics: list[str] | None = None, progress=None) -> LabBag:
    """Markers and plates of a bag. ``plate_topics`` None: every ForcePlate topic.

    Topics whose messages share one layout are read in bulk (:mod:`bulk_read`,
    :mod:`cdr_columns`); others, and damaged files, message by message with rosbags."""
    store = typestore()
    info = _metadata_info(path)
    columns: dict[str, tuple] = {}
    raw: dict[str, list] = {}
    if info is not None and info.storage is not None:
        warnings: list[str] = []
        wanted, plates_wanted = _wanted(info.topics, mocap_topic, plate_topics, path, warnings)
        columns = _bulk_columns(info, wanted, mocap_topic, store)
        if all(t in columns or not info.counts.get(t) for t in wanted):
            for t in wanted:
                got, meant = len(columns[t][1]) if t in columns else 0, info.counts.get(t, 0)
                if got < meant:
                    warnings.append(f'{t}: {got} of the {meant} messages in metadata.yaml '
                                    'found (bag cut short?)')
            if progress is not None:
                total = sum(info.counts.get(t, 0) for t in wanted)
                progress(total, total)
            return _lab_bag(columns, raw, info.topics, mocap_topic, plates_wanted, store,
                            warnings)
    warnings = []
    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:                              # noqa: BLE001 - any reader error
        raise BagError(f'cannot open bag {path}: {exc}') from exc
    try:
        topics = {c.topic: c.msgtype for c in reader.connections}
        wanted, plates_wanted = _wanted(topics, mocap_topic, plate_topics, path, warnings)
        cons = [c for c in reader.connections if c.topic in wanted and c.topic not in columns]
        raw = {c.topic: [] for c in cons}
        total = sum(c.msgcount for c in reader.connections if c.topic in wanted)
        done = sum(c.msgcount for c in reader.connections if c.topic in columns)
        if progress is not None:
            progress(done, total)
        try:
            for k, (con, _ts, data) in enumerate(reader.messages(connections=cons) if cons
                                                 else ()):
                raw[con.topic].append(data)
                if progress is not None and k % 20000 == 0:
                    progress(done + k, total)
        except Exception as exc:                          # noqa: BLE001 - truncated storage
            warnings.append(f'bag ended early ({exc}); using the {sum(map(len, raw.values()))} '
                            'messages read')
            complete = False
        else:
            complete = True
        for c in cons:                   # damage the reader skipped without an error
            if len(raw[c.topic]) < c.msgcount:
                warnings.append(f'{c.topic}: {len(raw[c.topic])} of {c.msgcount} messages '
                                'could be read')
                complete = False
    finally:
        reader.close()
    lab = _lab_bag(columns, raw, topics, mocap_topic, plates_wanted, store, warnings)
    lab.complete = complete
    return lab


def _lab_bag(columns, raw, topics, mocap_topic, plates_wanted, store, warnings) -> LabBag:
    markers = None
    if mocap_topic in columns:
        markers = marker_data(*columns[mocap_topic], warnings)
    elif raw.get(mocap_topic):
        markers = decode_markers(raw[mocap_topic], store, warnings)
    plates = []
    for topic in plates_wanted:
        if topic in columns:
            name, *arrays = columns[topic]
            plates.append(plate_data(topic, name, *arrays, warnings))
        elif raw.get(topic):
            plates.append(decode_plate(topic, raw[topic], store, warnings))
        else:
            warnings.append(f'{topic}: no messages')
    return LabBag(markers, plates, warnings, topics)
