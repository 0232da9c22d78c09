"""Causal (live) detectors, ROS-free: decided from the past only, accurate within a frame."""
import numpy as np
import pytest

from gait_analysis.events.offline import match_events
from gait_analysis.events.live import FootStream, stream_markers
from gait_analysis.events.plate_stream import PlateStream
from gait_analysis.io.marker_sets import recognise
from test_gait_events import MOT, TRC, _synthetic, read_mot, read_trc
from gait_analysis.events.offline import detect_events


def _names(markers, side):
    c = recognise(markers.names)
    return c.heel[side], c.toe[side]


def _stream(markers, learn_s=1.0):
    """Events of both feet, each with the time of the frame that decided it."""
    return [(e, float(markers.t[i])) for e, i in stream_markers(markers, learn_s=learn_s)]


@pytest.fixture(scope='module')
def synth():
    rec = _synthetic(steps=12)
    return rec, _stream(rec.markers)


def test_live_marker_events_are_causal(synth):
    rec, decided = synth
    frame = 0.01
    learnt = rec.markers.t[0] + 1.0                         # learn_s
    # decided at or after the event (never from the future), at most ~0.25 s later; an
    # event inside the learning second is decided where it ends (the learning window's
    # frames go through the detectors then)
    lag = np.array([t_dec - e.time_s for e, t_dec in decided if e.time_s >= learnt])
    assert lag.min() >= -frame and lag.max() < 0.25, lag
    early = [(e.time_s, t_dec) for e, t_dec in decided if e.time_s < learnt]
    assert all(t_dec >= learnt - frame for _, t_dec in early), early
    assert sum(abs(t_dec - learnt) <= frame for _, t_dec in early) >= 2, early


@pytest.mark.parametrize('kind', ['heel_strike', 'heel_off', 'toe_off'])
def test_live_marker_events_within_a_frame(synth, kind):
    """After the first stance of each foot (fixed levels until then; learnt from the past
    stances and swings after it), the live events fall within a frame of the truth."""
    rec, decided = synth
    frame = 0.01
    events = [e for e, _ in decided]
    ref = [e for e in rec.truth if e.type == kind and
           (kind != 'heel_off' or e.source_id == 'heel_lift')]
    ref = [e for e in ref if e.time_s > rec.markers.t[0] + 1.2]      # after learning
    n, hits, err = match_events(ref, [e for e in events if e.type == kind], frame)
    assert len(err) >= n - 1, (kind, n, len(err))
    assert np.median(np.abs(err)) <= frame, (kind, err)


def test_live_marker_events_agree_with_the_plates_on_the_real_trial():
    m, plates = read_trc(TRC), read_mot(MOT)
    live = [e for e, _ in _stream(m)]
    fp = [e for e in detect_events(m, plates)[0] if e.source == 'force_plate'
          and e.time_s > m.t[0] + 1.0]                      # what the live stream can see
    n, hits, err = match_events(fp, live, 1 / 60)
    assert n >= 3 and hits >= n - 1, (n, hits, err)


def test_foot_stream_rejects_time_going_back_and_skips_nan():
    fs = FootStream('left', names=('L.Heel', 'L.Toe.Tip'))
    assert fs.push(0.0, float('nan'), 0.05) == []
    fs.push(0.01, 0.05, 0.05)
    with pytest.raises(ValueError, match='not after'):
        fs.push(0.005, 0.05, 0.05)


def test_plate_stream_matches_offline_contacts():
    m, plates = read_trc(TRC), read_mot(MOT)
    offline = [e for e in detect_events(m, plates)[0] if e.source == 'force_plate']
    for p in plates:
        ps = PlateStream(p.name, 20.0, 15.0, 0.05)
        live = []
        for i, t in enumerate(p.t):
            live += ps.push(float(t), float(p.force[i, 2]), tuple(p.cop[i, :2]))
        want = sorted((e.time_s, e.type) for e in offline if e.source_id == p.name)
        got = sorted((t, k) for k, t in live)
        assert [k for _, k in got] == [k for _, k in want]
        assert np.allclose([t for t, _ in got], [t for t, _ in want], atol=1e-9)


def test_foot_stream_standing_still_stays_bounded_then_walks_on(synth):
    """A minute of quiet standing (both heights at their contact level) in the middle of a
    walk: the buffer stays bounded, nothing is reported while standing, and the events of
    the walk afterwards are still found."""
    rec, _ = synth
    m = rec.markers
    fs = FootStream('right', names=_names(m, 'right'))
    heel, toe = m.marker(fs.heel_name)[:, 2], m.marker(fs.toe_name)[:, 2]
    out, longest = [], 0
    half = len(m.t) // 2
    for i in range(half):
        out += fs.push(float(m.t[i]), float(heel[i]), float(toe[i]))
    t_stand = float(m.t[half - 1])
    level_h, level_t = float(np.min(heel[:half])), float(np.min(toe[:half]))
    standing = [fs.push(t_stand + 0.01 * (k + 1), level_h, level_t) for k in range(6000)]
    longest = len(fs.t)
    shift = 60.0 + 0.01
    after = []
    for i in range(half, len(m.t)):
        after += fs.push(float(m.t[i]) + shift, float(heel[i]), float(toe[i]))
    assert longest <= 2 * FootStream.KEEP_S * 100 + 2
    assert sum(len(e) for e in standing) <= 2         # at most the stance it stood in
    kinds = {e.type for e in after}
    # toe-off: the live lift rule misses it on this gait (see SLOW_LIFT)
    assert {'heel_strike', 'heel_off'} <= kinds, kinds


def test_the_streaming_filter_is_scipys_sosfilt_sample_by_sample():
    from scipy.signal import butter, sosfilt, sosfilt_zi
    from gait_analysis.events.sos_stream import SosStream
    rng = np.random.default_rng(3)
    x = np.cumsum(rng.normal(0, 1e-3, (3, 400)), axis=1) + np.array([[0.05], [0.02], [0.03]])
    sos = butter(4, 30 / 50, output='sos')
    want, _ = sosfilt(sos, x, axis=-1, zi=sosfilt_zi(sos)[:, None, :] * x[None, :, :1])
    s = SosStream(sos, x[:, 0])
    got = np.array([s.step(list(x[:, i])) for i in range(x.shape[1])]).T
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)
    assert abs(got[0, 0] - x[0, 0]) < 1e-12          # started at rest at the first value
    with pytest.raises(ValueError):
        SosStream(np.ones((2, 5)), [0.0])
