"""Incremental strides (StrideTracker) against the batch computation, and the preference
store's refusals (oversized subjects, databases that are not ours)."""

import numpy as np
import pytest

from gait_analysis.gait_event import GaitEvent
from gait_analysis.study.preferences import PreferenceError, PreferenceStore
from gait_analysis.study.spatiotemporal import strides
from gait_analysis.study.stride_tracker import StrideTracker


def _session(n_strides=40, seed=1):
    """Events of a walk reported by plates and markers, each with its own latency: a list of
    (arrival time, event)."""
    rng = np.random.default_rng(seed)
    out = []
    t = 0.0
    for _ in range(n_strides):
        T = 1.1 + 0.05 * rng.standard_normal()
        for side, phase in (('right', 0.0), ('left', 0.5)):
            hs, ho, to = t + phase * T, t + (phase + 0.3) * T, t + (phase + 0.62) * T
            for typ, te in (('heel_strike', hs), ('heel_off', ho), ('toe_off', to)):
                # markers: a few ms off the plate, arriving up to 0.1 s later
                m = te + 0.008 * rng.standard_normal()
                out.append((m + 0.1 * rng.random(), GaitEvent(m, side, typ, 'markers')))
                if typ != 'heel_off' and rng.random() < 0.8:          # plates, not always
                    out.append((te + 0.002, GaitEvent(te, side, typ, 'force_plate')))
        t += T
    return sorted(out, key=lambda a: a[0])


def test_incremental_strides_equal_the_batch_ones():
    arrivals = _session()
    tr = StrideTracker(settle_s=0.5)
    got = []
    for _, ev in arrivals:
        got += tr.push(ev)
    got += tr.flush()
    want = strides([ev for _, ev in arrivals])
    assert len(want) >= 70
    key = lambda s: (s.side, round(s.t_start_s, 9))          # noqa: E731
    assert sorted(map(key, got)) == sorted(map(key, want))
    by = {key(s): s for s in want}
    for s in got:
        w = by[key(s)]
        assert s.stance_time_s == pytest.approx(w.stance_time_s)
        assert s.heel_off_percent == pytest.approx(w.heel_off_percent, nan_ok=True)


def test_plate_events_seconds_behind_the_marker_ones_still_win():
    """A busy detector node serves its 100 Hz marker stream ahead of its 1 kHz plates: the
    plate reports of the same events come 3 s (stream time) after the marker ones. Once the
    plates have reported at all, the strides are built from the plate events, as in the
    batch computation (before that the tracker cannot know they will come)."""
    events = [ev for _, ev in _session(30, seed=4)]
    arrivals = sorted(((ev.time_s + (3.0 if ev.source == 'force_plate' else 0.05), ev)
                       for ev in events), key=lambda a: a[0])
    tr = StrideTracker(settle_s=0.5)
    got = []
    for _, ev in arrivals:
        got += tr.push(ev)
    got += tr.flush()
    want = {(s.side, round(s.t_start_s, 9)): s for s in strides(events) if s.t_start_s > 4}
    got = [s for s in got if s.t_start_s > 4]
    assert len(got) == len(want) >= 50
    for s in got:
        assert s.stance_time_s == pytest.approx(want[(s.side, round(s.t_start_s, 9))]
                                                .stance_time_s)


def test_tracker_state_stays_small_and_restarts_on_a_new_recording():
    arrivals = _session(200)
    tr = StrideTracker()
    n = 0
    for _, ev in arrivals:
        n += len(tr.push(ev))
        assert all(len(v) < 20 for v in tr._settled.values())
        assert all(len(v) < 40 for v in tr._pending.values())
    assert n > 350
    # the same walk again from t = 0 (a replayed bag): strides come again
    again = sum(len(tr.push(ev)) for _, ev in arrivals[:200])
    assert again > 0


def test_preference_store_refuses_oversized_subjects_and_foreign_databases(tmp_path,
                                                                       foreign_sqlite):
    store = PreferenceStore(str(tmp_path / 'p.sqlite'))
    with pytest.raises(PreferenceError, match='at most 64'):
        store.record('x' * 65, '0.98', 3)
    with pytest.raises(PreferenceError, match='printable'):
        store.record('bad\nname', '0.98', 3)
    store.record('S1', '0.98', 3)
    store.close()
    assert PreferenceStore(str(tmp_path / 'p.sqlite')).table().shape[0] == 1   # ours: reused
    bag = foreign_sqlite
    before = bag.read_bytes()
    with pytest.raises(PreferenceError, match='not a ToeTune preference database'):
        PreferenceStore(str(bag))
    assert bag.read_bytes() == before and not (tmp_path / 'walk_0.db3-wal').exists()
    with pytest.raises(PreferenceError, match='directory'):
        PreferenceStore(str(tmp_path))
    (tmp_path / 'text.sqlite').write_text('not a database at all ' * 100)
    with pytest.raises(PreferenceError, match='preference database'):
        PreferenceStore(str(tmp_path / 'text.sqlite'))
