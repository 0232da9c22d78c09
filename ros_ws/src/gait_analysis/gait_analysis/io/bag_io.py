"""rosbag2 files (sqlite3 or mcap) of lab recordings, through ``rosbags`` (Jazzy typestore).

Topics: one mocap topic of toe_msgs/msg/MarkerFrame (all markers of a frame per message) and
one toe_msgs/msg/ForcePlate topic per plate. Reading returns :mod:`lab_data` arrays and a
list of warnings (out-of-order stamps, dropped frames, ...); unreadable input raises
:class:`BagError` with the reason.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np
import yaml
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from . import cdr_rows
from .bulk_read import BulkReadError, read_fixed
from ..gait_event import SIDES, SOURCES, TYPES, sort_events
from .lab_data import MarkerData, PlateData

MARKER_TYPE = 'toe_msgs/msg/MarkerFrame'
PLATE_TYPE = 'toe_msgs/msg/ForcePlate'
EVENT_TYPE = 'toe_msgs/msg/GaitEvent'
DEFAULT_MOCAP_TOPIC = '/mocap/markers'
DEFAULT_PLATE_PREFIX = '/force_plates/'


class BagError(ValueError):
    pass


def _msg_dir() -> str:
    try:
        from ament_index_python.packages import get_package_share_directory
        d = os.path.join(get_package_share_directory('toe_msgs'), 'msg')
        if os.path.isdir(d):
            return d
    except Exception:                                     # noqa: BLE001 - source tree
        pass
    here = os.path.dirname(os.path.abspath(__file__))
    return os.path.join(here, '..', '..', '..', 'toe_msgs', 'msg')      # src/toe_msgs/msg


_STORE = None


def typestore():
    """Jazzy typestore with the toe_msgs lab messages registered."""
    global _STORE
    if _STORE is None:
        store = get_typestore(Stores.ROS2_JAZZY)
        types = {}
        for name in ('MarkerFrame', 'ForcePlate', 'GaitEvent'):
            with open(os.path.join(_msg_dir(), f'{name}.msg')) as f:
                types.update(get_types_from_msg(f.read(), f'toe_msgs/msg/{name}'))
        store.register(types)
        _STORE = store
    return _STORE


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _ns(t: float) -> tuple[int, int]:
    sec = int(np.floor(t))
    return sec, int(round((t - sec) * 1e9)) % 1_000_000_000


# ---------------------------------------------------------------------------- writing
def _writer(path: str, storage: str, zstd_chunks: bool = False) -> Writer:
    """A rosbags writer of a new bag directory (``storage`` 'sqlite3' or 'mcap')."""
    plugin = {'sqlite3': StoragePlugin.SQLITE3, 'mcap': StoragePlugin.MCAP}[storage]
    if zstd_chunks and storage != 'mcap':
        raise ValueError('zstd chunks need the mcap storage')
    writer = Writer(path, version=9, storage_plugin=plugin)
    if zstd_chunks:
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    return writer


def write_lab_bag(path: str, markers: MarkerData | None, plates: list[PlateData],
                  mocap_topic: str = DEFAULT_MOCAP_TOPIC,
                  plate_prefix: str = DEFAULT_PLATE_PREFIX, storage: str = 'sqlite3',
                  frame_id: str = 'lab', progress=None, zstd_chunks: bool = False) -> dict:
    """Write markers and plates as a rosbag2 directory; returns {topic: message count}.
    ``zstd_chunks``: zstd-compressed chunks (mcap storage only)."""
    store = typestore()
    Header = store.types['std_msgs/msg/Header']
    Time = store.types['builtin_interfaces/msg/Time']
    Point = store.types['geometry_msgs/msg/Point']
    Vector3 = store.types['geometry_msgs/msg/Vector3']
    MF, FP = store.types[MARKER_TYPE], store.types[PLATE_TYPE]
    streams = []                                      # (stamps, connection, (n, L) rows)
    counts = {}
    with _writer(path, storage, zstd_chunks) as w:
        if markers is not None and len(markers.t):
            con = w.add_connection(mocap_topic, MARKER_TYPE, typestore=store)
            sec, ns = _ns(float(markers.t[0]))
            first = MF(header=Header(stamp=Time(sec=sec, nanosec=ns), frame_id=frame_id),
                       frame_number=int(markers.frame[0]), marker_names=list(markers.names),
                       positions=[Point(x=0.0, y=0.0, z=0.0) for _ in markers.names])
            rows = cdr_rows.encode_markers(store.serialize_cdr(first, MARKER_TYPE), markers.t,
                                           markers.frame, markers.positions)
            streams.append((np.asarray(markers.t, float), con, rows))
            counts[mocap_topic] = len(markers.t)
        for p in plates:
            topic = plate_prefix + p.name
            con = w.add_connection(topic, PLATE_TYPE, typestore=store)
            counts[topic] = len(p.t)
            if not len(p.t):
                continue
            mom = p.moment if p.moment is not None else np.zeros_like(p.force)
            free = p.free_moment if p.free_moment is not None else np.zeros(len(p.t))
            zero = Vector3(x=0.0, y=0.0, z=0.0)
            first = FP(header=Header(stamp=Time(sec=0, nanosec=0), frame_id=frame_id),
                       plate_name=p.name, force=zero, moment=zero,
                       center_of_pressure=Point(x=0.0, y=0.0, z=0.0), free_moment=0.0)
            rows = cdr_rows.encode_plates(store.serialize_cdr(first, PLATE_TYPE), p.t, p.force,
                                          mom, p.cop, free)
            streams.append((np.asarray(p.t, float), con, rows))
        if not streams:
            return counts
        # all messages in time order (ties: the order above), written one by one by rosbags
        t_all = np.concatenate([s[0] for s in streams])
        which = np.concatenate([np.full(len(s[0]), k) for k, s in enumerate(streams)])
        row = np.concatenate([np.arange(len(s[0])) for s in streams])
        order = np.argsort(t_all, kind='stable')
        stamps_ns = np.round(t_all * 1e9).astype(np.int64)
        views = [(con, memoryview(rows.tobytes()), rows.shape[1]) for _, con, rows in streams]
        for k, i in enumerate(order.tolist()):
            con, buf, n = views[which[i]]
            j = int(row[i])
            w.write(con, int(stamps_ns[i]), buf[j * n:(j + 1) * n])
            if progress is not None and k % 10000 == 0:
                progress(k, len(order))
    return counts


def write_events_bag(path: str, events, topic: str = '/gait_events/events',
                     storage: str = 'sqlite3', frame_id: str = '') -> int:
    """Gait events as toe_msgs/msg/GaitEvent on ``topic`` of a new bag, each at its event
    time (header stamp and bag timestamp); returns the number written."""
    store = typestore()
    G = store.types[EVENT_TYPE]
    Header = store.types['std_msgs/msg/Header']
    Time = store.types['builtin_interfaces/msg/Time']
    # the message's constants are named after the record's vocabularies
    codes = {'side': {n: getattr(G, 'SIDE_' + n.upper()) for n in SIDES},
             'type': {n: getattr(G, n.upper()) for n in TYPES},
             'source': {n: getattr(G, 'SOURCE_' + n.upper()) for n in SOURCES}}
    evs = sort_events(events)
    with _writer(path, storage) as w:
        con = w.add_connection(topic, EVENT_TYPE, typestore=store)
        for e in evs:
            sec, ns = _ns(e.time_s)
            msg = G(header=Header(stamp=Time(sec=sec, nanosec=ns), frame_id=frame_id),
                    side=codes['side'][e.side], type=codes['type'][e.type],
                    source=codes['source'][e.source], source_id=e.source_id,
                    confidence=float(e.confidence))
            w.write(con, sec * 1_000_000_000 + ns, store.serialize_cdr(msg, EVENT_TYPE))
    return len(evs)


# ---------------------------------------------------------------------------- reading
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
    first and last message of each are checked against the rosbags deserializer."""
    if info is None or info.storage is None:
        return {}
    try:
        blocks = read_fixed(info.files, info.storage, topics)
    except BulkReadError:
        return {}                        # read message by message (with its warnings)
    out = {}
    for topic, bl in blocks.items():
        if not bl:
            continue
        rows = bl[0] if len(bl) == 1 else np.concatenate(bl)
        try:
            if topic == mocap_topic:
                cols = cdr_rows.decode_markers(rows)
                ok = cols is not None and _same_markers(cols, rows, store)
            else:
                cols = cdr_rows.decode_plates(rows)
                ok = cols is not None and _same_plate(cols, rows, store)
        except ValueError:
            ok = False
        if ok:
            out[topic] = cols
    return out


def _same_markers(cols, rows, store) -> bool:
    names, t, frame, pos = cols
    for i in (0, len(rows) - 1):
        m = store.deserialize_cdr(rows[i].tobytes(), MARKER_TYPE)
        ref = [(p.x, p.y, p.z) for p in m.positions]
        if list(m.marker_names) != names or m.frame_number != frame[i] or \
                abs(_stamp(m) - t[i]) > 1e-9 or not np.allclose(ref, pos[i], equal_nan=True):
            return False
    return True


def _same_plate(cols, rows, store) -> bool:
    _name, t, force, moment, cop, free = cols
    for i in (0, len(rows) - 1):
        m = store.deserialize_cdr(rows[i].tobytes(), PLATE_TYPE)
        ref = (m.force.x, m.force.y, m.force.z, m.moment.z, m.center_of_pressure.x,
               m.free_moment)
        got = (*force[i], moment[i, 2], cop[i, 0], free[i])
        if abs(_stamp(m) - t[i]) > 1e-9 or not np.allclose(ref, got, equal_nan=True):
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
    :mod:`cdr_rows`); others, and damaged files, message by message with rosbags."""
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
        markers = _marker_data(*columns[mocap_topic], warnings)
    elif raw.get(mocap_topic):
        markers = _decode_markers(raw[mocap_topic], store, warnings)
    plates = []
    for topic in plates_wanted:
        if topic in columns:
            name, *arrays = columns[topic]
            plates.append(_plate_data(topic, name, *arrays, warnings))
        elif raw.get(topic):
            plates.append(_decode_plate(topic, raw[topic], store, warnings))
        else:
            warnings.append(f'{topic}: no messages')
    return LabBag(markers, plates, warnings, topics)


def _order(t: np.ndarray, what: str, warnings: list[str]) -> np.ndarray | slice:
    """Indices sorting stamps, dropping exact duplicates; warns when reordering was needed.
    A slice (no copy) when the stamps already increase."""
    if len(t) < 2 or bool((np.diff(t) > 0).all()):
        return slice(None)
    idx = np.argsort(t, kind='stable')
    if np.any(np.diff(t) < 0):
        warnings.append(f'{what}: {int(np.sum(np.diff(t) < 0))} out-of-order stamps sorted')
    ts = t[idx]
    keep = np.concatenate([[True], np.diff(ts) > 0])
    if not keep.all():
        warnings.append(f'{what}: {int((~keep).sum())} duplicate stamps dropped')
    return idx[keep]


def _decode_markers(raw, store, warnings) -> MarkerData:
    first = store.deserialize_cdr(raw[0], MARKER_TYPE)
    names = list(first.marker_names)
    n = len(raw)
    pos = np.full((n, len(names), 3), np.nan)
    t = np.empty(n)
    frame = np.empty(n, dtype=np.int64)
    bad = 0
    for i, data in enumerate(raw):
        m = store.deserialize_cdr(data, MARKER_TYPE)
        t[i], frame[i] = _stamp(m), m.frame_number
        if list(m.marker_names) != names:
            idx = {nm: k for k, nm in enumerate(m.marker_names)}
            for j, nm in enumerate(names):
                if nm in idx:
                    p = m.positions[idx[nm]]
                    pos[i, j] = (p.x, p.y, p.z)
            bad += 1
            continue
        pos[i] = [(p.x, p.y, p.z) for p in m.positions]
    if bad:
        warnings.append(f'mocap: {bad} frames with a different marker set (matched by name)')
    return _marker_data(names, t, frame, pos, warnings)


def _marker_data(names, t, frame, pos, warnings) -> MarkerData:
    idx = _order(t, 'mocap', warnings)
    t, frame, pos = t[idx], frame[idx], pos[idx]
    gaps = np.diff(frame)
    if len(gaps) and np.any(gaps > 1):
        warnings.append(f'mocap: {int(np.sum(gaps[gaps > 1] - 1))} dropped frames')
    nan_frames = int(np.sum(np.isnan(pos).any(axis=(1, 2))))
    if nan_frames:
        warnings.append(f'mocap: {nan_frames} frames with missing markers (NaN)')
    return MarkerData(t, frame, names, pos)


def _decode_plate(topic, raw, store, warnings) -> PlateData:
    """Per-message decode (messages of differing layouts)."""
    first = store.deserialize_cdr(raw[0], PLATE_TYPE)
    n = len(raw)
    t, f, c, mo, fr = np.empty(n), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), \
        np.empty(n)
    for i, data in enumerate(raw):
        m = store.deserialize_cdr(data, PLATE_TYPE)
        t[i] = _stamp(m)
        f[i] = (m.force.x, m.force.y, m.force.z)
        c[i] = (m.center_of_pressure.x, m.center_of_pressure.y, m.center_of_pressure.z)
        mo[i] = (m.moment.x, m.moment.y, m.moment.z)
        fr[i] = m.free_moment
    return _plate_data(topic, first.plate_name, t, f, mo, c, fr, warnings)


def _plate_data(topic, name, t, f, mo, c, fr, warnings) -> PlateData:
    idx = _order(t, topic, warnings)
    force = f[idx]
    finite = np.isfinite(force)
    if not finite.all():
        bad = int((~finite.all(axis=1)).sum())
        warnings.append(f'{topic}: {bad} samples with NaN force (treated as unloaded)')
        force = np.where(finite, force, 0.0)
    return PlateData(name or topic.rsplit('/', 1)[-1], t[idx], force, c[idx], mo[idx], fr[idx])
