"""scripts/bench_events_accuracy.py: the marker-only accuracy benchmark runs end to end (one
synthetic rate, one gaitkit method) and scores what it measures."""
import importlib.util
import json
import os

import pytest

from ros_helpers import REPO_ROOT


def _bench():
    spec = importlib.util.spec_from_file_location(
        'bench_events_accuracy', os.path.join(REPO_ROOT, 'scripts', 'bench_events_accuracy.py'))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_score_counts_hits_bias_and_misses():
    from gait_analysis.gait_event import GaitEvent
    bench = _bench()
    ref = [GaitEvent(t, 'left', 'heel_strike', 'force_plate', 1.0, 'p') for t in (1.0, 2.0, 3.0)]
    test = [GaitEvent(t, 'left', 'heel_strike', 'markers', 1.0, 'm') for t in (1.004, 2.02)]
    s = bench.score(ref, test, 0.01)['heel_strike']
    assert (s['n'], s['matched'], s['within_frame']) == (3, 2, 1)
    assert s['bias_ms'] == pytest.approx(12.0) and s['errors_ms'] == [4.0, 20.0]
    assert bench.score(ref, test, 0.01)['toe_off']['n'] == 0


def test_benchmark_runs_with_gaitkit(tmp_path):
    pytest.importorskip('gaitkit')
    bench = _bench()
    out = tmp_path / 'bench.json'
    assert bench.main(['--rates', '100', '--steps', '4', '--methods', 'zeni',
                       '--json', str(out)]) == 0
    res = json.loads(out.read_text())
    names = [t['trial'] for t in res['trials']]
    assert names == ['real (shared trial)', 'synthetic 100 Hz']
    real, syn = res['trials']
    assert real['plate_events'] == 8 and syn['plate_events'] >= 6
    for t in res['trials']:
        assert set(t['methods']) == {'toetune', 'gaitkit:zeni'}
        hs = t['methods']['toetune']['heel_strike']
        assert hs['within_frame'] == hs['n'] > 0            # ToeTune's heel strikes
        assert 'error' not in t['methods']['gaitkit:zeni']
        assert t['methods']['gaitkit:zeni']['heel_strike']['matched'] > 0
