"""End to end: replay a synthetic bag (known events) through gait_events -> toe_optimizer
(active setpoints) -> gait_analysis (stance timing), while a client standing in for the
prosthesis controller keeps calling get_stiffness; the optimizer is killed and restarted
mid-replay and must come back with the same cached schedule."""
import json
import os
import subprocess
import threading
import time

import pytest
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from toe_msgs.msg import GaitEvent, StiffnessSchedule, StiffnessSetpoint, StrideTiming
from toe_msgs.srv import GetStiffness

from gait_analysis.events.live import LEARN_S       # gait_events' learn_s (its default)
from ros_helpers import LATCHED, REPO_ROOT, Launched, RosClient, wait_for
from toe_opt.event_codes import domain_walk, full_steps, opening_codes
from toe_opt.model.gait_domains import domains_for

pytestmark = [pytest.mark.slow, pytest.mark.serial]   # live timing: alone on the machine
RUN = os.path.join(REPO_ROOT, 'scripts', 'run')
RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
TYPE = {0: 'heel_strike', 1: 'foot_flat', 2: 'heel_off', 3: 'toe_off', 4: 'toe_strike',
        5: 'toe_joint_off'}


@pytest.fixture
def client():
    c = RosClient('controller_stand_in')
    yield c
    c.close()


def _graph_ready(client, event_listeners: int) -> bool:
    """gait_events is up (its inputs and output are in the graph) and everybody listens."""
    n = client.node
    ok = (n.count_publishers('/gait_events/events') >= 1
          and n.count_subscribers('/gait_events/events') >= event_listeners
          and n.count_subscribers('/mocap/markers') >= 1
          and n.count_subscribers('/force_plates/plate_0') >= 1)
    if ok:
        time.sleep(0.5)                  # let the matched endpoints finish their handshake
    return ok


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _optimizer(cache, log):
    return Launched('toe_opt', 'optimizer', '--ros-args', '-p', f'cache_dir:={cache}',
                    log_path=log)


def test_replay_through_all_three_nodes(tmp_path, client):
    bag, truth_path = str(tmp_path / 'synth'), str(tmp_path / 'truth.json')
    r = subprocess.run([RUN, 'gait_analysis', 'synth_bag', '--model', '9link', '--steps', '16',
                        '--out', bag, '--truth', truth_path], capture_output=True, text=True,
                       timeout=180)
    assert r.returncode == 0, r.stderr
    truth = json.load(open(truth_path))
    cache = str(tmp_path / 'cache')
    events, setpoints, strides, schedules = [], [], [], []
    client.node.create_subscription(GaitEvent, '/gait_events/events', events.append, RELIABLE)
    setpoint_t = []
    client.node.create_subscription(
        StiffnessSetpoint, '/toe_optimizer/active_setpoint',
        lambda m: (setpoints.append(m), setpoint_t.append(time.monotonic())), RELIABLE)
    client.node.create_subscription(StrideTiming, '/gait_analysis/stride_timing',
                                    strides.append, RELIABLE)
    client.node.create_subscription(StiffnessSchedule, '/toe_optimizer/stiffness_schedule',
                                    schedules.append, LATCHED)
    ge = Launched('gait_analysis', 'gait_events', log_path=str(tmp_path / 'ge.log'))
    an = Launched('gait_analysis', 'analysis', '--ros-args', '-p',
                  f'db_path:={tmp_path}/prefs.sqlite', log_path=str(tmp_path / 'an.log'))
    opt = _optimizer(cache, str(tmp_path / 'opt1.log'))
    answers, stop = [], threading.Event()

    def controller():
        cli = client.node.create_client(GetStiffness, '/toe_optimizer/get_stiffness')
        req = GetStiffness.Request(selector=GetStiffness.Request.BY_PHASE, phase=0.9)
        while not stop.is_set():
            t = time.monotonic()
            ok = False
            if cli.service_is_ready():
                resp = cli.call(req, timeout_sec=1.0)
                ok = resp is not None and resp.success
                if ok:
                    answers.append((t, resp.solution_id))
            if not ok:
                answers.append((t, None))
            time.sleep(0.05)                   # 20 Hz: a controller polling, not a load test
        client.node.destroy_client(cli)

    th = threading.Thread(target=controller, daemon=True)
    try:
        # the nominal 9-link request is the shipped reference: cached at once
        assert wait_for(lambda: schedules, timeout=120), opt.output()
        # everyone listening to the events (test, optimizer, analysis) before the replay
        assert wait_for(lambda: _graph_ready(client, 3), timeout=30)
        sched_id = schedules[-1].solution_id
        th.start()
        # half speed: on two cores the five processes of this test share, gait_events needs
        # most of one for the 2 kHz of plate samples (scripts/bench_gait_events.py)
        # (a loaded machine slows it further: the replay waits up to 240 s for gait_events to
        # acknowledge its last plate samples, not its default 60 s)
        rep = subprocess.Popen([RUN, 'gait_analysis', 'replay', bag, '--rate', '0.5',
                                '--drain-timeout', '240'],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # SIGKILL mid-replay, once the pipeline has delivered (process start-up varies: a
        # fixed delay here once killed the optimizer before its first setpoint)
        assert wait_for(lambda: len(setpoint_t) >= 2, timeout=30), (ge.output(), opt.output())
        assert rep.poll() is None, 'the replay ended before the optimizer was killed'
        opt.kill()
        killed_at = time.monotonic()
        opt = _optimizer(cache, str(tmp_path / 'opt2.log'))
        out, err = rep.communicate(timeout=400)
        assert rep.returncode == 0, err
        assert wait_for(lambda: time.monotonic() - killed_at > 3 and answers and
                        answers[-1][1] == sched_id, timeout=60)
        # the replay is acknowledged when the samples are queued at gait_events; on a busy
        # machine the detector works through them seconds later: wait for its last events
        last_true = max(e['time_s'] for e in truth if e['type'] in ('heel_strike', 'toe_off'))
        assert wait_for(lambda: any(_stamp(e) > last_true - 0.01 for e in events), timeout=60)
        n_strides = -1

        def strides_settled():               # the analysis flushes after a 2 s pause
            nonlocal n_strides
            done, n_strides = len(strides) == n_strides, len(strides)
            return done
        assert wait_for(strides_settled, timeout=30, period=3.0)
    finally:
        stop.set()
        th.join(timeout=5)
        for n in (ge, an, opt):
            n.stop()

    # 1. events: the true heel strikes and toe-offs, from the plates, median error <= 2 ms
    #    (the optimal walker's toe force hovers near the threshold before some toe-offs)
    fp = [(e.header.stamp.sec + e.header.stamp.nanosec * 1e-9, e.side, TYPE[e.type])
          for e in events if e.source == GaitEvent.SOURCE_FORCE_PLATE]
    errs, named = [], []
    for tr in truth:
        if tr['type'] not in ('heel_strike', 'toe_off'):
            continue
        side = 1 if tr['side'] == 'right' else 0
        near = [abs(t - tr['time_s']) for t, s, k in fp if s == side and k == tr['type']]
        errs.append(min(near) if near else float('inf'))
        named.append((tr['side'], tr['type'], round(tr['time_s'], 4), round(errs[-1], 4)))
    errs.sort()
    assert errs[len(errs) // 2] <= 0.002 and sum(e < 0.002 for e in errs) >= 0.75 * len(errs), \
        [n for n in named if n[3] >= 0.002]
    # 2. setpoints follow the events through the schedule's rule (either side's event opens
    #    the same domain): recompute the expected domain of every event
    sched = schedules[-1]
    opening = {}
    for sp in sched.setpoints:
        code = sp.domain_name.split('_')[0]
        mirror = {'L': 'R', 'R': 'L'}[code[0]] + code[1:]
        opening[code] = opening[mirror] = sp.domain_name
    suffix = {0: 'HS', 1: 'TS', 2: 'HO', 3: 'TO', 4: 'TS', 5: 'TJO'}
    expected = [opening['LR'[e.side] + suffix[e.type]] for e in events
                if 'LR'[e.side] + suffix[e.type] in opening]
    got = [s.domain_name for s in setpoints]
    # the optimizer was down for a moment: its setpoints are a contiguous-order subsequence
    pos = in_order = 0
    for g in got:
        if g in expected[pos:]:
            pos = expected.index(g, pos) + 1
            in_order += 1
    assert in_order >= len(got) - 1, (got, expected)
    # setpoints before the kill and again after the restart
    assert sum(t < killed_at for t in setpoint_t) >= 1, setpoint_t
    assert sum(t > killed_at + 1.0 for t in setpoint_t) >= 3, (setpoint_t, killed_at)
    # 3. stance timing against the truth (right and left stances, heel strike to toe-off)
    true_stance = []
    for side in ('left', 'right'):
        ev = sorted((e['time_s'], e['type']) for e in truth if e['side'] == side
                    and e['type'] in ('heel_strike', 'toe_off'))
        true_stance += [b[0] - a[0] for a, b in zip(ev, ev[1:])
                        if a[1] == 'heel_strike' and b[1] == 'toe_off']
    assert strides, 'no stride timing published'
    err = sorted(min(abs(s.stance_time_s - t) for t in true_stance) for s in strides)
    # median within 5 ms; the walker's toe force hovers near the threshold before some
    # toe-offs, so single stances may be off by a few tens of ms
    assert err[len(err) // 2] < 0.005 and sum(e < 0.015 for e in err) >= 0.75 * len(err), \
        ([round(e, 4) for e in err], [(s.side, round(s.stance_time_s, 4)) for s in strides],
         [round(t, 4) for t in true_stance])
    # 4. the controller always got an answer except during the short restart gap, and then
    #    the same cached schedule
    gaps, last_ok = [], None
    for t, sid in answers:
        if sid is not None:
            if last_ok is not None:
                gaps.append(t - last_ok)
            last_ok = t
            assert sid == sched_id
    assert max(gaps) < 15.0, max(gaps)
    assert sum(1 for _, sid in answers if sid) > 50


def test_run_pipeline_starts_the_launch_file_executables(tmp_path, client):
    """scripts/run_pipeline = tuning.launch.py without ros2 launch: same nodes, same YAML."""
    params = tmp_path / 'tuning.yaml'
    base = open(os.path.join(REPO_ROOT, 'ros_ws', 'src', 'toe_opt', 'config',
                             'tuning.yaml')).read()
    params.write_text(base.replace('toe_optimizer:\n  ros__parameters:\n',
                                   f'toe_optimizer:\n  ros__parameters:\n'
                                   f'    cache_dir: {tmp_path}/cache\n')
                      .replace('gait_analysis:\n  ros__parameters:\n',
                               f'gait_analysis:\n  ros__parameters:\n'
                               f'    db_path: {tmp_path}/prefs.sqlite\n'))
    schedules = []
    client.node.create_subscription(StiffnessSchedule, '/toe_optimizer/stiffness_schedule',
                                    schedules.append, LATCHED)
    log = open(tmp_path / 'pipeline.log', 'wb')
    proc = subprocess.Popen([os.path.join(REPO_ROOT, 'scripts', 'run_pipeline'), str(params)],
                            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        assert wait_for(lambda: schedules, timeout=120), open(tmp_path / 'pipeline.log').read()
        names = set()

        def seen():
            names.update(n for n, _ns in client.node.get_node_names_and_namespaces())
            return {'gait_events', 'toe_optimizer', 'gait_analysis'} <= names
        assert wait_for(seen, timeout=30), names
        assert schedules[-1].model == '9link'
    finally:
        os.killpg(proc.pid, 2)
        proc.wait(timeout=30)
        log.close()
    assert proc.returncode is not None


# The real trial's contact sequence (the other foot comes down flat only after this foot's
# toe-off): the optimizer runs in it, so that its schedule's domains are the subject's.
SEQUENCE = 'ts-after-to'
NAMES = [d.name for d in domains_for('9link', SEQUENCE)]
# the domain the other foot's heel strike opens: a step is full once its stance foot's own
# heel strike (that domain, one step earlier) is in the recording
STRUCK = NAMES[opening_codes(NAMES)['LHS']]
FIX = os.path.join(REPO_ROOT, 'tests', 'fixtures', 'opensim_walk')
TRC, MOT = (os.path.join(FIX, f) for f in ('subject01_walk1.trc', 'subject01_walk1_grf.mot'))


def _full_steps(walk):
    return [s for s in full_steps(walk, NAMES[0])
            if any(n == STRUCK and t < s[0][0] for t, n in walk)]


def _offline_events():
    from gait_analysis.events.offline import detect_events
    from gait_analysis.io.lab_data import read_mot, read_trc
    return detect_events(read_trc(TRC), read_mot(MOT))[0]


def test_the_offline_walk_of_the_real_trial_has_full_steps_in_order():
    walk = domain_walk(NAMES, [(e.time_s, e.side, e.type) for e in _offline_events()])
    steps = _full_steps(walk)
    assert len(steps) >= 2, walk
    for step in steps:
        assert [name for _, name in step] == NAMES, step


def test_replay_of_the_real_trial(tmp_path, client):
    """The shared real trial, converted to a bag and replayed: live force-plate events equal
    the offline ones; the optimizer, in the trial's own contact sequence, answers each event
    with a setpoint, and its ``~/active_setpoint`` walks through every domain of the schedule
    in order for each full step, entering each within a frame of the offline events."""
    bag = str(tmp_path / 'walk')
    r = subprocess.run([RUN, 'gait_analysis', 'import_trc', TRC, '--grf', MOT, '--out', bag],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    events, setpoints, schedules = [], [], []
    client.node.create_subscription(GaitEvent, '/gait_events/events', events.append, RELIABLE)
    client.node.create_subscription(StiffnessSetpoint, '/toe_optimizer/active_setpoint',
                                    setpoints.append, RELIABLE)
    client.node.create_subscription(StiffnessSchedule, '/toe_optimizer/stiffness_schedule',
                                    schedules.append, LATCHED)
    ge = Launched('gait_analysis', 'gait_events', log_path=str(tmp_path / 'ge.log'))
    opt = Launched('toe_opt', 'optimizer', '--ros-args', '-p',
                   f'cache_dir:={tmp_path / "cache"}', '-p', f'sequence:={SEQUENCE}', '-p',
                   'toe_model:=passive', log_path=str(tmp_path / 'opt.log'))
    side = {0: 'left', 1: 'right'}

    def live_walk():
        return domain_walk(NAMES, [(_stamp(e), side[e.side], TYPE[e.type]) for e in events])

    def entered():
        return [s.domain_name for i, s in enumerate(setpoints)
                if i == 0 or s.domain_name != setpoints[i - 1].domain_name]
    try:
        # the shipped passive reference of this sequence answers the nominal subject: no solve
        assert wait_for(lambda: schedules, timeout=120), opt.output()
        assert schedules[-1].sequence == SEQUENCE
        assert [sp.domain_name for sp in schedules[-1].setpoints] == NAMES
        assert wait_for(lambda: _graph_ready(client, 2), timeout=30)
        # real time: the plate events lag the markers by the node's backlog, which a faster
        # replay (and a loaded machine) stretches in recording time
        rep = subprocess.run([RUN, 'gait_analysis', 'replay', bag, '--rate', '1'],
                             capture_output=True, text=True, timeout=120)
        assert rep.returncode == 0, rep.stderr
        offline = _offline_events()
        want = sorted((round(e.time_s, 6), e.side, e.type) for e in offline
                      if e.source == 'force_plate')

        def live():
            return sorted((round(_stamp(e), 6), side[e.side], TYPE[e.type]) for e in events
                          if e.source == GaitEvent.SOURCE_FORCE_PLATE)
        # live decides toe-offs causally; a contact still open at the end has no toe-off
        assert wait_for(lambda: len(live()) >= len(want) - 1, timeout=20), (live(), want)
        got = live()
        assert all(g in want for g in got), (got, want)
        # every event that opens a domain is answered with that domain's setpoint, except
        # one that arrives late (stamped before the one that opened the current domain).
        # Events gait_events publishes before its publisher has matched the optimizer's
        # subscription are dropped by DDS (volatile QoS): the replay's first events, within
        # the learning second, may go unanswered (seen once in four CI runs); none after

        def answered():
            walk, e = live_walk(), entered()
            lost = len(walk) - len(e)
            return bool(e) and lost >= 0 and [n for _, n in walk[lost:]] == e and \
                all(t < LEARN_S for t, _ in walk[:lost])
        assert wait_for(answered, timeout=10), (entered(), live_walk())
        assert ge.alive() and opt.alive()
    finally:
        ge.stop()
        opt.stop()
    # the marker detectors learn their levels over the first second (gait_events learn_s)
    # and then take that second's frames: the first full step, which begins inside it, is
    # walked too (its marker events decided when learning ends). Each full step of the
    # offline walk is walked live, every domain in order, each entered within a frame
    # (60 Hz) of the offline entry. (What follows a step may skip a domain shorter than the
    # detectors' decision delays: the next step's 11 ms LTO_RTS opens after its RTS.)
    frame = 1 / 60
    off = domain_walk(NAMES, [(e.time_s, e.side, e.type) for e in offline])
    steps = _full_steps(off)
    assert len(steps) >= 2, off
    walk = live_walk()
    for step in steps:
        t_end = next(t for t, _ in off if t > step[-1][0])
        got = [(t, n) for t, n in walk if step[0][0] - frame <= t < t_end - frame]
        assert [n for _, n in got] == NAMES, (step, got)
        for (t, name), (t0, _) in zip(got, step):
            assert abs(t - t0) <= frame, (name, t, t0, walk, off)
