"""Writing rosbag2 files (sqlite3 or mcap) of lab recordings and of gait events, through
``rosbags``: one toe_msgs/msg/MarkerFrame topic, one toe_msgs/msg/ForcePlate topic per plate;
messages in time order, stamps [s] as header stamps and bag timestamps."""
from __future__ import annotations

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

from . import cdr_rows
from ..gait_event import SIDES, SOURCES, TYPES, sort_events
from .bag_types import (DEFAULT_MOCAP_TOPIC, DEFAULT_PLATE_PREFIX, EVENT_TYPE, MARKER_TYPE,
                        PLATE_TYPE, typestore)
from .lab_data import MarkerData, PlateData


def _ns(t: float) -> tuple[int, int]:
    sec = int(np.floor(t))
    return sec, int(round((t - sec) * 1e9)) % 1_000_000_000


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
