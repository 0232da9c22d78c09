"""Bulk bag reading (bulk_read, message_rows, cdr_rows + cdr_columns) against rosbags' per-message path."""
import os
import zlib

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from gait_analysis.io import bag_read, bag_types, bag_write
from gait_analysis.io import mcap_rows, message_rows
from gait_analysis.io import cdr_columns, cdr_rows
from gait_analysis.io.bulk_read import BulkReadError, read_fixed
from gait_analysis.io.lab_data import MarkerData, PlateData


def _recording(n_frames=250, n_markers=7, seed=1):
    rng = np.random.default_rng(seed)
    t = 1000.0 + np.arange(n_frames) / 100.0                       # stamps past 1e3 s
    pos = rng.normal(size=(n_frames, n_markers, 3))
    pos[5, 2] = np.nan                                             # a marker not seen
    names = [f'M{k}' for k in range(n_markers - 1)] + ['R.Toe.Tip']
    markers = MarkerData(t, np.arange(n_frames) + 7, names, pos)
    plates = []
    for k in range(2):
        tp = 1000.0 + np.arange(10 * n_frames) / 1000.0
        f = rng.normal(size=(len(tp), 3)) * 100
        cop = np.where(rng.random((len(tp), 1)) < 0.3, np.nan, rng.normal(size=(len(tp), 3)))
        plates.append(PlateData(f'plate_{k}', tp, f, cop, rng.normal(size=(len(tp), 3)),
                                rng.normal(size=len(tp))))
    return markers, plates


def _per_message(path):
    """The reference: every message deserialized by rosbags."""
    orig = bag_read._bulk_columns
    bag_read._bulk_columns = lambda *a, **k: {}
    try:
        return bag_read.read_lab_bag(path)
    finally:
        bag_read._bulk_columns = orig


def _same(a, b):
    assert a.markers.names == b.markers.names
    for f in ('t', 'frame', 'positions'):
        assert np.array_equal(getattr(a.markers, f), getattr(b.markers, f), equal_nan=True), f
    assert [p.name for p in a.plates] == [p.name for p in b.plates]
    for x, y in zip(a.plates, b.plates):
        for f in ('t', 'force', 'cop', 'moment', 'free_moment'):
            assert np.array_equal(getattr(x, f), getattr(y, f), equal_nan=True), f


def test_cdr_rows_encode_decode_like_rosbags():
    store = bag_types.typestore()
    m, plates = _recording(20, 3)
    T = store.types
    first = T['toe_msgs/msg/MarkerFrame'](
        header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=0, nanosec=0),
                                        frame_id='vicon_world'),
        frame_number=0, marker_names=m.names,
        positions=[T['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=0.0)] * len(m.names))
    tpl = store.serialize_cdr(first, 'toe_msgs/msg/MarkerFrame')
    rows = cdr_rows.encode_markers(tpl, m.t, m.frame, m.positions)
    for i in (0, 5, 19):
        msg = store.deserialize_cdr(rows[i].tobytes(), 'toe_msgs/msg/MarkerFrame')
        assert msg.header.frame_id == 'vicon_world' and msg.frame_number == m.frame[i]
        assert abs(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 - m.t[i]) < 1e-9
        assert np.array_equal([(p.x, p.y, p.z) for p in msg.positions], m.positions[i],
                              equal_nan=True)
    names, t, frame, pos = cdr_columns.decode_markers(rows)
    assert names == m.names and np.array_equal(frame, m.frame)
    assert np.allclose(t, m.t, atol=1e-9, rtol=0) and np.array_equal(pos, m.positions,
                                                                      equal_nan=True)
    # a frame with other marker names (same byte length) is not decoded in bulk
    other = first.__class__(header=first.header, frame_number=1,
                            marker_names=['N0'] + m.names[1:], positions=first.positions)
    mixed = np.concatenate([rows, np.frombuffer(
        store.serialize_cdr(other, 'toe_msgs/msg/MarkerFrame'), np.uint8)[None]])
    assert cdr_columns.decode_markers(mixed) is None
    p = plates[0]
    zero = T['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=0.0)
    fp = T['toe_msgs/msg/ForcePlate'](
        header=first.header, plate_name=p.name, force=zero, moment=zero,
        center_of_pressure=T['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=0.0), free_moment=0.0)
    rows = cdr_rows.encode_plates(store.serialize_cdr(fp, 'toe_msgs/msg/ForcePlate'), p.t,
                                  p.force, p.moment, p.cop, p.free_moment)
    msg = store.deserialize_cdr(rows[3].tobytes(), 'toe_msgs/msg/ForcePlate')
    assert (msg.force.x, msg.moment.y, msg.free_moment) == (p.force[3, 0], p.moment[3, 1],
                                                           p.free_moment[3])
    name, t, force, moment, cop, free = cdr_columns.decode_plates(rows)
    assert name == p.name and np.array_equal(force, p.force) and np.array_equal(
        cop, p.cop, equal_nan=True) and np.array_equal(moment, p.moment)
    with pytest.raises(ValueError):
        cdr_rows.plate_layout(b'\x01\x00\x00\x00' + bytes(40))         # big-endian header


@pytest.mark.parametrize('storage,compressed', [('sqlite3', False), ('mcap', False),
                                                ('mcap', True)])
def test_bulk_read_equals_per_message_read(tmp_path, monkeypatch, storage, compressed):
    m, plates = _recording()
    bag = str(tmp_path / 'bag')
    bag_write.write_lab_bag(bag, m, plates, storage=storage, zstd_chunks=compressed)
    ref = _per_message(bag)
    # the bulk path does not need the rosbags reader at all for such a bag
    monkeypatch.setattr(bag_read, 'Reader', None)
    got = bag_read.read_lab_bag(bag)
    monkeypatch.undo()
    assert got.warnings == ref.warnings
    _same(got, ref)
    assert np.allclose(got.markers.positions, m.positions, equal_nan=True)
    # files straight from bulk_read: every message of a topic, rows of one length
    files = [os.path.join(bag, f) for f in os.listdir(bag) if f.endswith(('.db3', '.mcap'))]
    blocks = read_fixed(files, storage, ['/mocap/markers', '/force_plates/plate_1', '/nope'])
    if storage == 'mcap':
        with open(files[0], 'rb') as f:
            chunks = mcap_rows.summary(f.read())[1]
        assert {c['compression'] for c in chunks} == {'zstd' if compressed else ''}
    assert not blocks['/nope'] and len(blocks['/mocap/markers']) == 250
    assert len(blocks['/force_plates/plate_1']) == 2500
    assert sum(len(b) for _, b in blocks['/force_plates/plate_1'].blocks(999)) == 2500


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_mixed_layouts_fall_back_to_per_message(tmp_path, monkeypatch, storage):
    """Frames with another marker set (another length) and a plate whose frame_id changes:
    read per message, values matched by name, nothing lost. (Blocks of one row: the odd
    message is met in a later block than the first.)"""
    store = bag_types.typestore()
    T = store.types
    H, Tm = T['std_msgs/msg/Header'], T['builtin_interfaces/msg/Time']
    P, V = T['geometry_msgs/msg/Point'], T['geometry_msgs/msg/Vector3']
    bag = str(tmp_path / 'mixed')
    monkeypatch.setattr(message_rows, 'BLOCK_BYTES', 1)
    monkeypatch.setattr(message_rows, 'MIN_BLOCK_ROWS', 1)
    with Writer(bag, version=9, storage_plugin=StoragePlugin[storage.upper()]) as w:
        cm = w.add_connection('/mocap/markers', 'toe_msgs/msg/MarkerFrame', typestore=store)
        cp = w.add_connection('/force_plates/p', 'toe_msgs/msg/ForcePlate', typestore=store)
        for k in range(6):
            names = ['A', 'B'] if k != 3 else ['B', 'A', 'Extra']
            pos = [P(x=float(k), y=float(names.index(n)), z=0.0) for n in names]
            msg = T['toe_msgs/msg/MarkerFrame'](header=H(stamp=Tm(sec=k, nanosec=0),
                                                         frame_id='lab'),
                                                frame_number=k, marker_names=names,
                                                positions=pos)
            w.write(cm, k * 10**9, store.serialize_cdr(msg, 'toe_msgs/msg/MarkerFrame'))
            fp = T['toe_msgs/msg/ForcePlate'](
                header=H(stamp=Tm(sec=k, nanosec=0), frame_id='lab' if k < 4 else 'mat'),
                plate_name='p', force=V(x=0.0, y=0.0, z=float(k)), moment=V(x=0.0, y=0.0, z=0.0),
                center_of_pressure=P(x=0.0, y=0.0, z=0.0), free_moment=0.0)
            w.write(cp, k * 10**9 + 1, store.serialize_cdr(fp, 'toe_msgs/msg/ForcePlate'))
    lab = bag_read.read_lab_bag(bag)
    assert lab.markers.names == ['A', 'B']
    assert np.array_equal(lab.markers.positions[3], [[3, 1, 0], [3, 0, 0]])   # by name
    assert any('different marker set' in w for w in lab.warnings)
    assert np.array_equal(lab.plates[0].force[:, 2], np.arange(6))
    files = [os.path.join(bag, f) for f in os.listdir(bag) if f.endswith(('.db3', '.mcap'))]
    found = read_fixed(files, storage, ['/mocap/markers', '/force_plates/p'])
    # sqlite3 sees at once that the frames differ in length; mcap when it meets the frame
    assert found['/mocap/markers'] is None or cdr_columns.decode_markers(
        found['/mocap/markers']) is None
    assert cdr_columns.decode_plates(found['/force_plates/p']) is None       # frame_id 'mat'


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_decoding_in_small_blocks_gives_the_same_arrays(tmp_path, monkeypatch, storage):
    """Rows decoded a few at a time, in any order (as the two threads take them), give the
    arrays of one whole block, to the bit; a frame with other names (same byte length) in
    a late block still makes the topic fall back."""
    m, plates = _recording(300, 5)
    bag = str(tmp_path / 'bag')
    bag_write.write_lab_bag(bag, m, plates, storage=storage)
    files = [os.path.join(bag, f) for f in os.listdir(bag) if f.endswith(('.db3', '.mcap'))]
    found = read_fixed(files, storage, ['/mocap/markers', '/force_plates/plate_0'])
    whole = (cdr_columns.decode_markers(found['/mocap/markers']),
             cdr_columns.decode_plates(found['/force_plates/plate_0']))
    monkeypatch.setattr(message_rows, 'BLOCK_BYTES', 1)
    monkeypatch.setattr(message_rows, 'MIN_BLOCK_ROWS', 7)
    for k, make in enumerate((cdr_columns.marker_columns, cdr_columns.plate_columns)):
        cols = make(found[['/mocap/markers', '/force_plates/plate_0'][k]])
        spans = cols.spans()
        assert len(spans) > 40
        for span in spans[::-1]:                                     # last block first
            cols.decode(span)
        got = cols.result()
        assert got[0] == whole[k][0]                                 # names / plate name
        for a, b in zip(got[1:], whole[k][1:]):
            assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True)
    store = bag_types.typestore()
    rows = np.stack([np.frombuffer(found['/mocap/markers'].row(i), np.uint8)
                     for i in range(len(found['/mocap/markers']))])
    msg = store.deserialize_cdr(rows[290].tobytes(), 'toe_msgs/msg/MarkerFrame')
    msg.marker_names[0] = 'MX'                                      # 'M0' -> 'MX'
    rows[290] = np.frombuffer(store.serialize_cdr(msg, 'toe_msgs/msg/MarkerFrame'), np.uint8)
    assert cdr_columns.decode_markers(rows) is None


def test_damaged_mcap_is_reported_not_misread(tmp_path):
    m, plates = _recording(100, 3)
    bag = str(tmp_path / 'cut')
    bag_write.write_lab_bag(bag, m, plates, storage='mcap')
    path = [os.path.join(bag, f) for f in os.listdir(bag) if f.endswith('.mcap')][0]
    with pytest.raises(BulkReadError):
        with open(path, 'r+b') as f:
            f.truncate(os.path.getsize(path) * 2 // 3)
        read_fixed([path], 'mcap', ['/mocap/markers'])
    try:
        lab = bag_read.read_lab_bag(bag)
    except bag_types.BagError as exc:
        assert 'bag' in str(exc)
    else:
        assert lab.warnings, 'a cut mcap must be reported'


def test_rows_at_offsets_check_each_record_head():
    """Rows gathered from offsets: the bytes after each head, in order; a head unlike the
    first record's fixed bytes stops the read (RowsDiffer), and offsets past the buffer
    are refused up front."""
    buf = np.zeros(100, np.uint8)
    starts = np.array([0, 30, 60])
    for k, s in enumerate(starts):
        buf[s:s + 2] = (5, 8)                         # head: type 5, length 8
        buf[s + 2:s + 10] = np.arange(8) + 10 * k
    rows = message_rows.Rows.at_offsets(buf, starts, 8, head=2, fixed=bytes([5, 8]))
    got = np.concatenate([b for _, b in rows.blocks(2)])
    assert np.array_equal(got, np.arange(8) + 10 * np.arange(3)[:, None])
    assert rows.row(-1) == bytes(np.arange(8, dtype=np.uint8) + 20)
    buf[61] = 9                                       # the third record claims 9 bytes
    with pytest.raises(message_rows.RowsDiffer):
        list(rows.blocks(2))
    with pytest.raises(BulkReadError):
        message_rows.Rows.at_offsets(buf, np.array([0, 95]), 8, head=2)


def _set_chunk_crcs(path: str) -> list[int]:
    """Write each chunk's CRC of its (uncompressed) records into its header, as writers
    other than rosbags do; the byte offsets of the chunks' records."""
    data = bytearray(open(path, 'rb').read())
    bases = []
    for ch in mcap_rows.summary(bytes(data))[1]:
        s = ch['start']                   # op, length, 2 times, size, crc, compression, n
        clen = int.from_bytes(data[s + 37:s + 41], 'little')
        nbytes = int.from_bytes(data[s + 41 + clen:s + 49 + clen], 'little')
        base = s + 49 + clen
        unpack = mcap_rows._decompressor(ch['compression']) or bytes
        records = unpack(bytes(data[base:base + nbytes]))
        data[s + 33:s + 37] = zlib.crc32(records).to_bytes(4, 'little')
        bases.append(base)
    open(path, 'wb').write(data)
    return bases


@pytest.mark.parametrize('compressed', [False, True])
def test_mcap_chunk_checksums_are_checked(tmp_path, compressed):
    """A chunk with a CRC is read in bulk when it matches; one changed byte in its records
    is refused by the bulk reader and reported by the read, never decoded."""
    m, plates = _recording(120, 3)
    bag = str(tmp_path / 'crc')
    bag_write.write_lab_bag(bag, m, plates, storage='mcap', zstd_chunks=compressed)
    path = [os.path.join(bag, f) for f in os.listdir(bag) if f.endswith('.mcap')][0]
    bases = _set_chunk_crcs(path)
    assert len(read_fixed([path], 'mcap', ['/mocap/markers'])['/mocap/markers']) == 120
    lab = bag_read.read_lab_bag(bag)
    assert lab.complete and np.array_equal(lab.markers.positions, m.positions, equal_nan=True)
    with open(path, 'r+b') as f:
        f.seek(bases[0] + 500)
        b = f.read(1)
        f.seek(bases[0] + 500)
        f.write(bytes([b[0] ^ 0xFF]))
    with pytest.raises(BulkReadError, match='checksum'):
        read_fixed([path], 'mcap', ['/mocap/markers'])
    lab = bag_read.read_lab_bag(bag)
    assert not lab.complete and any('checksum' in w for w in lab.warnings)
    if compressed:                   # a damaged frame header: the codec's own error
        with open(path, 'r+b') as f:
            f.seek(bases[0] + 1)
            f.write(b'\xff')
        with pytest.raises(BulkReadError, match='cannot be decompressed'):
            read_fixed([path], 'mcap', ['/mocap/markers'])
        lab = bag_read.read_lab_bag(bag)
        assert not lab.complete and lab.warnings
