"""The live session (events/live_session.py), ROS-free: the foot on each plate told by the
markers, streams that lag each other, a replayed recording, bad input warned once."""
import heapq

import numpy as np
import pytest

from gait_analysis.events.config import DetectionConfig
from gait_analysis.events.live_session import THROTTLE_S, LiveSession
from gait_analysis.events.offline import detect_events
from gait_analysis.io.lab_data import read_mot, read_trc
from test_gait_events import MOT, TRC


class Clock:
    """A clock the test moves [s]."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


@pytest.fixture(scope='module')
def trial():
    m, plates = read_trc(TRC), read_mot(MOT)
    offline = [e for e in detect_events(m, plates)[0] if e.source == 'force_plate']
    return m, plates, offline


def _messages(m, plates, plate_lag_s=0.0):
    """(arrival time, kind, payload) of every frame and plate sample, in arrival order: the
    plates arrive ``plate_lag_s`` after their stamps (a node that lags on them)."""
    frames = ((float(t), 0, 'frame', (float(t), i))
              for i, t in enumerate(m.t))

    def samples(k, p):
        return ((float(t) + plate_lag_s, 1 + k, 'plate', (p, float(t), i))
                for i, t in enumerate(p.t))
    return heapq.merge(frames, *(samples(k, p) for k, p in enumerate(plates)))


def _feed(session, m, plates, clock, **kw):
    out = []
    for arrival, _, kind, payload in _messages(m, plates, **kw):
        clock.now = arrival
        if kind == 'frame':
            t, i = payload
            out += session.on_frame(t, m.names, m.positions[i])
        else:
            p, t, i = payload
            out += session.on_plate(p.name, t, float(p.force[i, 2]), tuple(p.cop[i, :2]))
    return [e for e in out if e.source == 'force_plate']


def _session(clock, log):
    return LiveSession(DetectionConfig(), learn_s=1.0, window_s=3.0,
                       log=lambda level, text: log.append((level, text)), clock=clock)


def _key(events):
    return [(e.side, e.type, e.source_id, round(e.time_s, 4)) for e in events]


@pytest.mark.parametrize('lag', [0.0, 2.0])
def test_plate_events_go_to_the_foot_the_markers_show(trial, lag):
    """Without plate_sides the foot is the one over the centre of pressure; plates that lag
    the markers by 2 s give the same events (they wait for no frames, the frames wait for
    them)."""
    m, plates, offline = trial
    log, clock = [], Clock()
    live = _feed(_session(clock, log), m, plates, clock, plate_lag_s=lag)
    assert len(offline) >= 4
    assert _key(sorted(live, key=lambda e: e.time_s)) == _key(offline)
    assert not [t for lv, t in log if lv == 'warning' and 'not assigned' in t], log


def test_a_replayed_recording_restarts_each_source_and_gives_the_same_events(trial):
    m, plates, offline = trial
    log, clock = [], Clock()
    s = _session(clock, log)
    first = _feed(s, m, plates, clock)
    again = _feed(s, m, plates, clock)
    assert _key(again) == _key(first) and len(first) == len(offline)
    restarts = [t for lv, t in log if 'a new recording' in t]
    assert len(restarts) == 1 + len(plates), restarts      # markers once, each plate once


def test_plate_events_wait_for_the_markers_of_their_own_recording(trial):
    """A node that lags serves the replayed plates before the last frames of the first pass:
    the new recording's plate events wait until the markers have restarted too."""
    m, plates, _ = trial
    log, clock = [], Clock()
    s = _session(clock, log)
    first = _feed(s, m, plates, clock)
    end = float(m.t[-1])
    # second pass: plates first, then frames (the markers still finishing the first pass
    # would have been served in between; here none remain)
    waiting = []
    for p in plates:
        for i, t in enumerate(p.t):
            waiting += s.on_plate(p.name, float(t), float(p.force[i, 2]), tuple(p.cop[i, :2]))
    assert waiting == []                          # no frames of this recording yet
    later = []
    for i, t in enumerate(m.t):
        clock.now = end + float(t)
        later += s.on_frame(float(t), m.names, m.positions[i])
    later = [e for e in later if e.source == 'force_plate']
    assert _key(sorted(later, key=lambda e: e.time_s)) == _key(first)


def test_bad_input_is_warned_at_most_once_a_second_and_nothing_raises():
    log, clock = [], Clock()
    s = _session(clock, log)
    names = ['L.Heel', 'L.Toe', 'R.Heel', 'R.Toe']
    xyz = np.zeros((4, 3))
    assert s.on_frame(0.0, names, xyz[:3]) == []           # names/positions disagree
    assert s.on_frame(0.01, [], np.empty((0, 3))) == []     # empty
    s.on_frame(0.02, names, xyz)
    for k in range(5):                                      # out of order, 5 times quickly
        clock.now = 0.1 * k
        assert s.on_frame(0.015, names, xyz) == []
    order = [t for _, t in log if 'not after the previous frame' in t]
    assert len(order) == 1
    clock.now = THROTTLE_S + 0.5
    s.on_frame(0.015, names, xyz)
    assert len([t for _, t in log if 'not after the previous frame' in t]) == 2
    assert any('different length' in t for _, t in log) and any('empty' in t for _, t in log)
    # a plate sample out of order or NaN: warned, ignored
    assert s.on_plate('p0', 1.0, 0.0, (0.0, 0.0)) == []
    assert s.on_plate('p0', 0.999, 0.0, (0.0, 0.0)) == []
    assert s.on_plate('p0', 1.001, float('nan'), (0.0, 0.0)) == []
    assert any('sample ignored' in t for _, t in log)
