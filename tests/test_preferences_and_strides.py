"""ROS-free cores: the preference store and per-stride spatiotemporal parameters."""
import math
import multiprocessing
import os
import signal
import sqlite3

import pytest

from gait_analysis.gait_event import GaitEvent, events_from_json, events_to_json
from gait_analysis.study.preferences import PreferenceError, PreferenceStore
from gait_analysis.study.spatiotemporal import strides, summarize


def test_record_validates_and_never_overwrites_silently(tmp_path):
    store = PreferenceStore(str(tmp_path / 'p.sqlite'))
    assert not store.record('S1', '0.98Nm/deg', 4).replaced
    with pytest.raises(PreferenceError, match='already rated'):
        store.record('S1', '0.98', 2)
    out = store.record('S1', '0.98', 2, update=True)
    assert out.replaced and out.previous == 4
    assert store.table().score.tolist() == [2]
    assert store.history()[0][2:4] == (4, 2)
    for bad in (0, 6, 2.5, True):
        with pytest.raises(PreferenceError, match='1..5'):
            store.record('S1', 'inf', bad)
    with pytest.raises(PreferenceError, match='unknown stiffness condition'):
        store.record('S1', '0.77', 3)
    with pytest.raises(PreferenceError, match='empty'):
        store.record(' ', '0', 3)


def _writer(path, n, conn):
    store = PreferenceStore(path)
    for i in range(n):
        store.record(f'S{i}', '0.56', 1 + i % 5)
        conn.send(i)            # acknowledged only after record() returned (committed)
    signal.pause()


def test_acknowledged_records_survive_sigkill(tmp_path):
    path = str(tmp_path / 'p.sqlite')
    parent, child = multiprocessing.Pipe()
    proc = multiprocessing.get_context('fork').Process(target=_writer, args=(path, 50, child))
    proc.start()
    acked = []
    while len(acked) < 50:
        acked.append(parent.recv())
    os.kill(proc.pid, signal.SIGKILL)
    proc.join()
    rows = sqlite3.connect(path).execute('SELECT count(*) FROM preference').fetchone()[0]
    assert rows == len(acked) == 50
    assert sqlite3.connect(path).execute('PRAGMA journal_mode').fetchone()[0] == 'wal'


def _ev(t, side, kind, src='force_plate'):
    return GaitEvent(time_s=t, side=side, type=kind, source=src)


def test_strides_from_events_and_heel_positions():
    evs = []
    for k in range(4):               # right: 1.1 s strides, stance 0.66 s, heel-off at 0.33 s
        t0 = 0.2 + 1.1 * k
        evs += [_ev(t0, 'right', 'heel_strike'), _ev(t0 + 0.33, 'right', 'heel_off', 'markers'),
                _ev(t0 + 0.66, 'right', 'toe_off')]
    evs.append(_ev(0.2 + 4.4, 'right', 'heel_strike'))
    # right heel advances 1.3 m per stride; left heel is 0.62 m behind it at right heel strike
    heel = lambda side, t: 1.3 * (t - 0.2) / 1.1 - (0.62 if side == 'left' else 0.0)
    out = strides(evs, heel_x=heel)
    assert len(out) == 4
    s = out[0]
    assert s.side == 'right' and s.stride_time_s == pytest.approx(1.1)
    assert s.stance_time_s == pytest.approx(0.66) and s.swing_time_s == pytest.approx(0.44)
    assert s.stance_percent == pytest.approx(60.0) and s.heel_off_percent == pytest.approx(30.0)
    assert s.stride_length_m == pytest.approx(1.3) and s.speed_m_s == pytest.approx(1.3 / 1.1)
    assert s.step_length_m == pytest.approx(0.62)
    summ = summarize(out)
    assert summ['stance_time_s']['n'] == 4 and summ['stance_time_s']['sd'] == pytest.approx(0, abs=1e-12)


def test_strides_skip_gaps_and_missing_toe_off():
    evs = [_ev(0.0, 'left', 'heel_strike'), _ev(1.0, 'left', 'heel_strike'),   # no toe-off
           _ev(1.6, 'left', 'toe_off'), _ev(2.1, 'left', 'heel_strike'),
           _ev(2.7, 'left', 'toe_off'), _ev(9.0, 'left', 'heel_strike')]       # gap
    out = strides(evs)
    assert [(s.t_start_s, s.t_end_s) for s in out] == [(1.0, 2.1)]
    assert math.isnan(out[0].heel_off_percent) and math.isnan(out[0].stride_length_m)


def test_event_json_round_trip_and_errors():
    evs = [_ev(0.5, 'left', 'toe_off'), _ev(0.1, 'right', 'heel_strike')]
    back = events_from_json(events_to_json(evs))
    assert back == sorted(evs)
    with pytest.raises(ValueError, match='event #0'):
        events_from_json('[{"time_s": 1, "side": "middle", "type": "toe_off"}]')
    with pytest.raises(ValueError, match='finite'):
        events_from_json('[{"time_s": NaN, "side": "left", "type": "toe_off"}]')


def test_stride_report_cli(tmp_path, capsys):
    from gait_analysis.stride_report import main
    evs = [_ev(0.0, 'left', 'heel_strike'), _ev(0.3, 'left', 'heel_off', 'markers'),
           _ev(0.65, 'left', 'toe_off'), _ev(1.1, 'left', 'heel_strike')]
    p = tmp_path / 'ev.json'
    p.write_text(events_to_json(evs))
    assert main([str(p), '--json', str(tmp_path / 'out.json')]) == 0
    assert 'left: stance 0.650' in capsys.readouterr().out
    p.write_text('[{"side": "left"}]')
    assert main([str(p)]) == 2
