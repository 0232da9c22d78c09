"""Lab-recording messages into :mod:`lab_data` arrays: per-message decoding of MarkerFrame and
ForcePlate CDR (rosbags' deserializer), and the checks every reading path shares (stamps
sorted and de-duplicated, dropped frames, NaN markers and forces), each reported as a line
in ``warnings``. Stamps [s], positions [m], forces [N], moments [N m]. ROS-free.
"""
from __future__ import annotations

import numpy as np
from toe_opt.stamps import stamp_to_s

from .bag_types import MARKER_TYPE, PLATE_TYPE
from .lab_data import MarkerData, PlateData


def stamp_of(msg) -> float:
    """A message's header stamp [s]."""
    return stamp_to_s(msg.header.stamp)


def order(t: np.ndarray, what: str, warnings: list[str]) -> np.ndarray | slice:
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


def decode_markers(raw, store, warnings) -> MarkerData:
    first = store.deserialize_cdr(raw[0], MARKER_TYPE)
    names = list(first.marker_names)
    n = len(raw)
    pos = np.full((n, len(names), 3), np.nan)
    t = np.empty(n)
    frame = np.empty(n, dtype=np.int64)
    bad = 0
    for i, data in enumerate(raw):
        m = store.deserialize_cdr(data, MARKER_TYPE)
        t[i], frame[i] = stamp_of(m), m.frame_number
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
    return marker_data(names, t, frame, pos, warnings)


def marker_data(names, t, frame, pos, warnings) -> MarkerData:
    idx = order(t, 'mocap', warnings)
    t, frame, pos = t[idx], frame[idx], pos[idx]
    gaps = np.diff(frame)
    if len(gaps) and np.any(gaps > 1):
        warnings.append(f'mocap: {int(np.sum(gaps[gaps > 1] - 1))} dropped frames')
    nan_frames = int(np.sum(np.isnan(pos).any(axis=(1, 2))))
    if nan_frames:
        warnings.append(f'mocap: {nan_frames} frames with missing markers (NaN)')
    return MarkerData(t, frame, names, pos)


def decode_plate(topic, raw, store, warnings) -> PlateData:
    """Per-message decode (messages of differing layouts)."""
    first = store.deserialize_cdr(raw[0], PLATE_TYPE)
    n = len(raw)
    t, f, c, mo, fr = np.empty(n), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), \
        np.empty(n)
    for i, data in enumerate(raw):
        m = store.deserialize_cdr(data, PLATE_TYPE)
        t[i] = stamp_of(m)
        f[i] = (m.force.x, m.force.y, m.force.z)
        c[i] = (m.center_of_pressure.x, m.center_of_pressure.y, m.center_of_pressure.z)
        mo[i] = (m.moment.x, m.moment.y, m.moment.z)
        fr[i] = m.free_moment
    return plate_data(topic, first.plate_name, t, f, mo, c, fr, warnings)


def plate_data(topic, name, t, f, mo, c, fr, warnings) -> PlateData:
    idx = order(t, topic, warnings)
    force = f[idx]
    finite = np.isfinite(force)
    if not finite.all():
        bad = int((~finite.all(axis=1)).sum())
        warnings.append(f'{topic}: {bad} samples with NaN force (treated as unloaded)')
        force = np.where(finite, force, 0.0)
    return PlateData(name or topic.rsplit('/', 1)[-1], t[idx], force, c[idx], mo[idx], fr[idx])
