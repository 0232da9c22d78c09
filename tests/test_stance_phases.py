"""Heel-off, foot-flat and toe-joint-off from markers, offline and live (ROS-free).

Synthetic trials carry a heel marker sitting behind and above the heel contact on the foot,
so that it is lower at heel strike than in flat foot and rises as the foot rotates flat:
the loading-response rise a heel-off detector must not take for heel rise."""
import numpy as np
import pytest

from gait_analysis.events.height_fits import lift_off
from gait_analysis.events.offline import detect_events, match_events
from gait_analysis.events.stance_phases import heel_rise, hinge_onset
from test_gait_events import MOT, TRC, read_mot, read_trc
from test_live_events import _stream

PHASES = ('foot_flat', 'heel_off', 'toe_joint_off')


def _trial(rate, seed, toe='actuated', sequence='paper'):
    from gait_analysis.events.synthetic import synthesize
    from toe_opt.model.gait_domains import domains_for
    from toe_opt.model.walker import Walker
    from toe_opt.solutions.reference import load_reference
    sol = load_reference('9link', toe, sequence)
    return synthesize(sol, Walker(sol.params),
                      [d.contacts for d in domains_for('9link', sequence)],
                      steps=8, marker_rate_hz=rate, seed=seed, heel_marker_m=(0.03, 0.03),
                      placement_m=0.005)


def _truth(rec, kind):
    return [e for e in rec.truth if e.type == kind and
            (kind != 'heel_off' or e.source_id == 'heel_lift')]


@pytest.fixture(scope='module', params=[60.0, 120.0])
def trial(request):
    rec = _trial(request.param, int(request.param) + 7)
    return rec, [e for e in detect_events(rec.markers, [])[0] if e.source == 'markers']


@pytest.mark.parametrize('kind', PHASES)
def test_offline_phases_within_a_frame_without_bias(trial, kind):
    rec, events = trial
    frame = 1.0 / rec.markers.rate_hz
    ref = _truth(rec, kind)
    n, hits, err = match_events(ref, [e for e in events if e.type == kind], frame)
    assert n >= 7 and len(err) == n, (kind, n, len(err))
    assert hits >= 0.95 * n, (kind, np.round(np.array(err) * 1e3, 1))
    assert abs(np.mean(err)) <= 0.010, (kind, np.mean(err))


def test_live_phases_agree_with_offline_after_the_first_stance(trial):
    rec, offline = trial
    frame = 1.0 / rec.markers.rate_hz
    live = [e for e, _ in _stream(rec.markers)]
    for kind in PHASES:
        second = {s: sorted(e.time_s for e in rec.truth if e.side == s and
                            e.type == 'heel_strike')[1] for s in ('left', 'right')}
        ref = [e for e in offline if e.type == kind and e.time_s > second[e.side]]
        n, hits, err = match_events(ref, [e for e in live if e.type == kind], frame)
        assert n >= 5 and len(err) >= n - 1, (kind, n, len(err))
        assert hits >= len(err) - 1, (kind, np.round(np.array(err) * 1e3, 1))


def test_live_foot_flat_is_decided_at_the_arrival_once_a_stance_has_shown_the_level(trial):
    """The plateau rule decides 0.1 s (its window) after the forefoot is down; from each
    foot's second struck stance on, the learnt level decides within a few frames, and the
    time is the plateau rule's (the test above checks it against offline). A foot's first
    stance is decided by the plateau rule or, inside the learning second, when it ends."""
    rec, _ = trial
    frame = 1.0 / rec.markers.rate_hz
    delays = {'left': [], 'right': []}
    for e, t_decided in sorted(_stream(rec.markers), key=lambda x: x[0].time_s):
        if e.type == 'foot_flat':
            delays[e.side].append(t_decided - e.time_s)
    for side, d in delays.items():
        assert len(d) >= 4, delays
        assert d[0] >= 0.09, delays                 # the plateau window (or learning): slow
        assert max(d[1:]) <= 0.03 + 2 * frame, delays


def test_arrival_needs_the_descent_and_fits_it_to_the_level():
    from gait_analysis.events.live_foot_flat import arrival
    t = np.arange(0.0, 0.1, 0.01)
    z = 0.05 + np.maximum(0.0, 0.2 * (0.055 - t))      # comes down at 0.2 m/s, lands at 55 ms
    a = None
    for n in range(3, len(t) + 1):                     # frame by frame, as a stream
        a = a or arrival(t[:n], z[:n], 0.05, 0.002, 0.015)
        if a:
            assert t[n - 1] == 0.06, n           # the first frame after the landing
            break
    assert a is not None and abs(a[0] - 0.055) < 1e-3, a
    assert arrival(t, np.full(len(t), 0.05), 0.05, 0.002, 0.015) is None     # down all along
    assert arrival(t[:4], z[:4], 0.05, 0.002, 0.015) is None                 # not yet down


def test_real_trial_heel_off_is_heel_rise_not_the_loading_rebound():
    """Every full stance between plate events: one heel-off, after 30 % of the stance (the
    rebound of the heel marker in loading response came 30-40 ms after heel strike), and
    the phases in their order."""
    m, plates = read_trc(TRC), read_mot(MOT)
    events, warnings = detect_events(m, plates)
    fp = sorted((e for e in events if e.source == 'force_plate'), key=lambda e: e.time_s)
    full = [(a, b) for p in {e.source_id for e in fp}
            for a, b in zip([e for e in fp if e.source_id == p],
                            [e for e in fp if e.source_id == p][1:])
            if a.type == 'heel_strike' and b.type == 'toe_off']
    assert len(full) == 2
    for a, b in full:
        mk = {k: [e.time_s for e in events if e.source == 'markers' and e.side == a.side
                  and e.type == k and a.time_s - 0.05 < e.time_s < b.time_s + 0.05]
              for k in ('heel_strike', 'foot_flat', 'heel_off', 'toe_joint_off', 'toe_off')}
        assert all(len(v) == 1 for v in mk.values()), mk
        assert (mk['heel_off'][0] - a.time_s) / (b.time_s - a.time_s) > 0.3, mk
        order = [mk[k][0] for k in ('heel_strike', 'foot_flat', 'heel_off', 'toe_joint_off',
                                    'toe_off')]
        assert order == sorted(order), mk
    assert not any('metatarsal' in w for w in warnings)


def test_without_an_mtp_marker_the_rest_is_still_found_and_it_says_so():
    m = read_trc(TRC)
    keep = [i for i, n in enumerate(m.names) if 'Toe.Lat' not in n and 'Toe.Med' not in n]
    from gait_analysis.io.lab_data import MarkerData
    m2 = MarkerData(m.t, m.frame, [m.names[i] for i in keep], m.positions[:, keep])
    events, warnings = detect_events(m2, [])
    assert any('no metatarsal-head marker on the right and left foot' in w and
               'no toe-joint-off' in w for w in warnings), warnings
    kinds = {e.type for e in events}
    assert {'heel_strike', 'heel_off', 'toe_off', 'foot_flat'} <= kinds
    assert 'toe_joint_off' not in kinds
    assert all(e.source_id.endswith('Toe.Tip') for e in events if e.type == 'foot_flat')


def test_hinge_finds_the_onset_and_heel_rise_ignores_a_v_dip():
    t = np.arange(0, 0.6, 0.01)
    z = 0.05 + 0.01 * t + np.where(t > 0.313, 4.0 * (t - 0.313) ** 2, 0.0)
    t0, rms = hinge_onset(t[5:50], z[5:50])
    assert t0 == pytest.approx(0.313, abs=0.002) and rms < 1e-6
    # a 15 mm V at the start (a loading response), then flat, then the rise
    dip = np.where(t < 0.12, -0.015 * (1 - np.abs(t - 0.06) / 0.06), 0.0)
    ho = heel_rise(t, z + dip, 0, len(t), 100.0)
    assert ho is not None and ho[0] == pytest.approx(0.313, abs=0.005), ho


def _hinge_by_matrix(t, z):
    """The hinge fit written out directly: every candidate's quadratic column, the line
    projected out by least squares (the formulation hinge.py evaluates by suffix sums)."""
    dt = np.median(np.diff(t))
    cands = np.arange(t[1], t[-2] + 1e-12, dt / 10)
    line = np.column_stack([np.ones_like(t), t - t.mean()])
    best = (np.inf, None)
    for c in cands:
        q = np.maximum(t - c, 0.0) ** 2
        a = np.column_stack([line, q])
        coef, *_ = np.linalg.lstsq(a, z, rcond=None)
        ss = float(np.sum((a @ coef - z) ** 2))
        if coef[2] > 0 and ss < best[0]:
            best = (ss, c)
    return best[1], np.sqrt(best[0] / len(t))


def test_batched_hinge_fits_are_each_segments_own():
    """hinge_onsets: each segment's answer is the same bits alone or beside others (live
    fits one, offline all stances at once), and the t0 a direct least-squares search over
    the same candidates finds (rms to 1e-6 relative); segments too short or without a
    rise give None."""
    from gait_analysis.events.hinge import hinge_onsets
    rng = np.random.default_rng(11)
    segs, truth = [], []
    for k in range(70):                          # more than one chunk of segments
        fs = (60.0, 100.0, 120.0, 200.0)[k % 4]
        n = int(rng.integers(6, 60))
        t = 3.0 + k + np.arange(n) / fs
        t0 = t[0] + rng.uniform(0.3, 0.7) * (t[-1] - t[0])
        z = (0.04 + 0.002 * (t - t[0]) + rng.uniform(2, 8) * np.maximum(t - t0, 0) ** 2
             + rng.normal(0, 2e-4, n))
        segs.append((t, z))
        truth.append(t0)
    segs += [(np.arange(4) / 100.0, np.zeros(4)), (np.arange(20) / 100.0, -np.arange(20.0) ** 2)]
    batch = hinge_onsets(segs)
    assert batch == [hinge_onsets([s])[0] for s in segs]
    assert batch == hinge_onsets(segs[::-1])[::-1]
    assert batch[-2] is None and batch[-1] is None
    for (t, z), got in zip(segs[:12], batch[:12]):
        want = _hinge_by_matrix(t, z)
        assert got[0] == pytest.approx(want[0], abs=1e-9)
        assert got[1] == pytest.approx(want[1], rel=1e-6)


def test_a_fast_lift_at_200_hz_is_timed_from_where_it_starts():
    # a filtered MTP height at 200 Hz (synthetic trial, seed 1200): it dips 1.8 mm below its
    # level and then rises 13 mm in 40 ms; the model's toe-joint-off is at 2.0067 s. The
    # lift's root lies more than three frames before the band between the levels.
    mm = [-1.41, -1.26, -1.14, -1.14, -1.30, -1.55, -1.76, -1.73, -1.29, -0.38, 1.03, 2.95,
          5.37, 8.29, 11.63]
    t = 1.97 + 0.005 * np.arange(len(mm))
    got = lift_off(t, 1e-3 * np.array(mm), 0, len(t), 0.0022, 0.0055)
    assert got is not None and got[0] == pytest.approx(2.0067, abs=0.005), got


def test_a_lift_within_one_frame_of_its_level_is_interpolated_from_that_level():
    # a live MTP at 60 Hz decided as soon as it has risen: the rise comes in one frame from
    # the level sample (4.1167 s); its low crossing lies between those two samples
    mm = [0.00, -0.26, -0.28, -0.20, -0.46, -1.11, -0.66, 0.32, -0.36, -0.45, -0.34, -0.67,
          -0.27, -0.54, -0.12, -0.09, -1.04, -0.31, -0.23, -0.40, 4.12]
    t = 3.8 + np.arange(len(mm)) / 60.0
    got = lift_off(t, 1e-3 * np.array(mm), 0, len(t), 0.002, 0.005)
    assert got is not None and t[-2] <= got[0] <= t[-1], got


def test_live_heel_strikes_after_the_first_stance_are_within_a_frame(trial):
    rec, _ = trial
    # the first stance of a foot may begin before the levels are known (learnt over the
    # first second): its heel's touch-down level still comes from that stance
    frame = 1.0 / rec.markers.rate_hz
    live = [e for e, _ in _stream(rec.markers) if e.type == 'heel_strike']
    for side in ('left', 'right'):
        truth = sorted(e.time_s for e in rec.truth if e.side == side and
                       e.type == 'heel_strike')[1:]
        got = [e.time_s for e in live if e.side == side]
        err = [min((g - t for g in got), key=abs) for t in truth]
        assert len(truth) >= 3 and all(abs(e) <= frame for e in err), \
            (side, np.round(np.array(err) * 1e3, 1))


def test_a_long_heel_rocker_is_not_heel_rise_offline_or_live():
    """The ts-after-to optimum rocks on its heel for 0.46 s before the forefoot comes down
    (foot-flat after the other foot's toe-off): the heel marker, behind and above the heel,
    rises about a centimetre as the foot rolls flat. Heel rise is searched from foot-flat
    on, so heel-off is the heel leaving the ground, offline and live, in every stance."""
    rec = _trial(100.0, 107, 'passive', 'ts-after-to')
    frame = 1.0 / rec.markers.rate_hz
    offline = [e for e in detect_events(rec.markers, [])[0] if e.source == 'markers']
    live = [e for e, _ in _stream(rec.markers)]
    for kind in ('foot_flat', 'heel_off'):
        ref = _truth(rec, kind)
        n, hits, err = match_events(ref, [e for e in offline if e.type == kind], frame)
        assert n == len(ref) >= 7 and len(err) == n, (kind, n, len(err))
        # (before: heel-offs 0.3 s early, in the rocker; the onset here is smoother than
        # the quadratic fit's, +5 ms late on average)
        assert max(np.abs(err)) < 2 * frame and abs(np.mean(err)) <= 0.010, \
            (kind, np.round(np.array(err) * 1e3, 1))
        second = {s: sorted(e.time_s for e in rec.truth if e.side == s and
                            e.type == 'heel_strike')[1] for s in ('left', 'right')}
        ref = [e for e in offline if e.type == kind and e.time_s > second[e.side]]
        n, hits, err = match_events(ref, [e for e in live if e.type == kind], frame)
        assert n >= 4 and hits == n, (kind, n, np.round(np.array(err) * 1e3, 1))
    for side in ('left', 'right'):
        ev = sorted((e for e in offline if e.side == side), key=lambda e: e.time_s)
        order = [e.type for e in ev if e.type in ('foot_flat', 'heel_off')]
        assert all(a != b for a, b in zip(order, order[1:])), order    # FF, HO, FF, HO ...


def test_batched_lift_offs_and_transitions_are_the_single_ones():
    """transitions.lift_offs / transitions (offline: every stance at once) give what
    height_fits.lift_off / transition (live: one window) give, to the bit: random windows
    of noisy lifts and descents at four rates, windows cut short, missing samples, rows
    that find nothing; each row only sees its caller's samples [floor, ceil)."""
    from gait_analysis.events.height_fits import lift_off, transition
    from gait_analysis.events.transitions import lift_offs, transitions
    rng = np.random.default_rng(17)
    for fs in (60.0, 100.0, 120.0, 200.0):
        t = 10.0 + np.arange(int(40 * fs)) / fs
        z = np.zeros_like(t)
        for k in range(40):                       # a lift, then a descent, each second
            t_up = 10.0 + k + rng.uniform(0.2, 0.4)
            t_dn = t_up + rng.uniform(0.3, 0.5)
            rise = rng.uniform(0.3, 3.0) * np.maximum(t - t_up, 0) ** rng.choice([1, 2])
            z += np.where(t < t_dn, rise, np.maximum(rise[np.searchsorted(t, t_dn)]
                                                     - 2.0 * (t - t_dn), 0.0))
        z = np.minimum(z, 0.05) + rng.normal(0, 3e-4, len(t)) - rng.uniform(0, 2e-3)
        z[rng.integers(0, len(t), 15)] = np.nan
        n = len(t)
        w0 = np.sort(rng.integers(0, n - 5, 120))
        w1 = np.minimum(w0 + rng.integers(3, int(1.2 * fs), 120), n)
        i0 = w0 + rng.integers(0, 4, 120)
        i1 = np.minimum(i0 + rng.integers(-2, int(fs), 120), w1)
        low, high = 0.002, 0.005
        dts = t[w0 + 1] - t[w0]
        want = [lift_off(t[a:b], z[a:b], s - a, e - a, low, high) for a, b, s, e in
                zip(w0, w1, i0, i1)]
        got = lift_offs(t, z, i0, i1, low, high, dts, w0, w1)
        assert got == want, fs
        assert sum(g is not None for g in got) > 30
        lev = rng.uniform(-1e-3, 1e-3, 120)
        for rising in (True, False):
            want = [transition(t[a:b], z[a:b] - v, s - a, e - a, low, high, rising)
                    for a, b, s, e, v in zip(w0, w1, i0, i1, lev)]
            got = transitions(t, z, i0, i1, lev, low, high, rising, dts, w0, w1)
            assert got == want, (fs, rising)
            assert sum(g is not None for g in got) > 10, (fs, rising)


def test_batched_foot_flats_are_the_single_ones():
    """stance_phases.foot_flats (offline: every stance at once) gives each stance what
    foot_flat gives on that stance's window (times and confidences to the bit), on a
    forefoot that comes down onto a plateau each second, at three rates, with windows that
    start on, before and after the plateau and windows too short for one."""
    from gait_analysis.events.batched_phases import foot_flats
    from gait_analysis.events.stance_phases import foot_flat, plateau_width, window_ranges
    rng = np.random.default_rng(23)
    for fs in (60.0, 100.0, 200.0):
        t = 5.0 + np.arange(int(30 * fs)) / fs
        phase = (t - 5.0) % 1.0
        arrive = 0.25 + 0.05 * np.sin(np.floor(t - 5.0))
        z = 0.03 + np.where(phase < arrive, 0.03 * (arrive - phase) ** 2 / arrive ** 2, 0.0)
        z = np.where(phase > 0.7, z + 0.2 * (phase - 0.7) ** 2, z) + rng.normal(0, 2e-4, len(t))
        rz = window_ranges(z, plateau_width(fs))
        n = len(t)
        w0 = np.sort(rng.integers(0, n - 10, 150))
        w1 = np.minimum(w0 + rng.integers(5, int(1.5 * fs), 150), n)
        i0 = w0 + rng.integers(0, 5, 150)
        i1 = np.minimum(i0 + rng.integers(0, int(fs), 150), w1)
        dts = t[w0 + 1] - t[w0]
        want = [foot_flat(t[a:b], z[a:b], s - a, e - a, fs, 0.002, 0.005, ranges=rz[a:b])
                for a, b, s, e in zip(w0, w1, i0, i1)]
        got = foot_flats(t, z, i0, i1, fs, 0.002, 0.005, rz, w0, w1, dts)
        assert [g and g[:2] for g in got] == [w and w[:2] for w in want], fs
        assert [g and g[2].start for g in got] == \
            [w and w[2].start + a for w, a in zip(want, w0)]
        assert sum(g is not None for g in got) > 40
        assert sum(g is not None and g[1] > 0.5 for g in got) >= 3      # fitted descents too


def test_batched_rise_windows_are_the_single_ones():
    """stance_phases.rise_windows (offline: every stance at once) finds, for each stance,
    the plateau and the deciding sample rise_window finds on that stance's own samples:
    heels that dip, settle and rise at three rates, windows cut before the rise, too short
    for a plateau, or with a missing sample."""
    from gait_analysis.events.batched_phases import rise_windows
    from gait_analysis.events.stance_phases import plateau_width, rise_window, window_ranges
    rng = np.random.default_rng(29)
    for fs in (60.0, 100.0, 200.0):
        t = np.arange(int(30 * fs)) / fs
        phase = t % 1.0
        rise = 0.45 + 0.1 * np.sin(np.floor(t))
        dip = np.where(phase < 0.12, -0.012 * (1 - np.abs(phase - 0.06) / 0.06), 0.0)
        z = (0.05 + dip + 0.003 * phase
             + np.where(phase > rise, 0.3 * (phase - rise) ** 2, 0.0)
             + rng.normal(0, 3e-4, len(t)))
        z[rng.integers(0, len(t), 10)] = np.nan
        rz = window_ranges(z, plateau_width(fs))
        n = len(t)
        w0 = np.sort(rng.integers(0, n - 10, 150))
        w1 = np.minimum(w0 + rng.integers(5, int(1.2 * fs), 150), n)
        i0 = w0 + rng.integers(0, int(0.3 * fs), 150)
        i1 = np.minimum(i0 + rng.integers(0, int(fs), 150), w1)
        want = [rise_window(z[a:b], s - a, e - a, fs, ranges=rz[a:b])
                for a, b, s, e in zip(w0, w1, i0, i1)]
        got = rise_windows(z, i0, i1, fs, rz, w0, w1)
        shift = [None if w is None else (w.plateau.start + a, w.plateau.level,
                                         w.plateau.range_m, w.decided + a)
                 for w, a in zip(want, w0)]
        assert [None if g is None else (g.plateau.start, g.plateau.level, g.plateau.range_m,
                                        g.decided) for g in got] == shift, fs
        assert sum(g is not None for g in got) > 20, fs


def test_batched_heel_strikes_are_the_single_ones():
    """batched_phases.heel_strikes gives each stance the stance level (percentile), the
    touch-down level (heel_strike_level) and the heel strike (touch_down) the single-stance
    calls give on that stance's own window: impact and soft landings, heels that land lower
    than their stance level, open stances, windows at the recording's edges."""
    from gait_analysis.events.batched_phases import heel_strikes
    from gait_analysis.events.height_fits import heel_strike_level, touch_down
    from gait_analysis.events.signals import percentile
    rng = np.random.default_rng(31)
    fs, win, low, impact = 100.0, 20, 0.002, 0.2
    t = np.arange(3000) / fs
    phase = t % 1.0
    speed = 0.3 + 1.5 * (np.floor(t) % 3 == 0)            # some landings soft, some hard
    z = np.where(phase < 0.3, 0.0, np.minimum(0.08, speed * (phase - 0.3) * (1.0 - phase)))
    z = z - 0.004 * np.exp(-((phase - 0.03) / 0.02) ** 2) + rng.normal(0, 2e-4, len(t))
    vz = np.gradient(z, t)
    i_a = np.concatenate([[0, 5], rng.integers(10, 2900, 120), [2990]])
    i_b = np.minimum(i_a + rng.integers(3, 90, len(i_a)), len(t) - 1)
    w0 = np.maximum(i_a - win - 5, 0)
    w1 = np.minimum(np.maximum(i_b, i_a + win) + 2 * win + 5, len(t))
    struck = rng.random(len(i_a)) > 0.1
    base, got = heel_strikes(t, z, vz, i_a, i_b, w0, w1, struck, win, low, impact)
    for r in range(len(i_a)):
        a, b = int(w0[r]), int(w1[r])
        tt, zz, vv = t[a:b], z[a:b], vz[a:b]
        ia, ib = int(i_a[r]) - a, int(i_b[r]) - a
        lev = percentile(zz[ia:ib], 10)
        assert repr(float(base[r])) == repr(lev)
        strike = heel_strike_level(zz[max(ia - win, 0):ia + win], lev, low)
        want = touch_down(tt, zz - strike, ia - win, ia + win, low, impact, vv) \
            if struck[r] else None
        assert got[r] == want, r
    assert sum(g is not None for g in got) > 20
