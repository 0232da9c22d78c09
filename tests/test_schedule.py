"""Stiffness schedule (ROS-free): lookups, event mapping, impedance states, spring choice."""
import math
import os

import numpy as np
import pytest

from toe_opt.model.anthropometry import Anthropometry
from toe_opt.model.gait_domains import domains_for
from toe_opt.tuning.schedule import build_schedule
from toe_opt.tuning.spring_catalogue import load_springs, recommend_spring
from toe_opt.solutions.solution import StepSolution
from toe_opt.model.stiffness import DEG
from toe_opt.collocation.transcription import Trajectory
from toe_opt.model.walker import Walker

SPRINGS = os.path.join(os.path.dirname(__file__), '..', 'ros_ws', 'src', 'toe_opt', 'config',
                       'springs.yaml')


def _synthetic(k_right, k_left, durations=(0.2, 0.1, 0.1, 0.1, 0.2), M=5, sequence='paper'):
    """A 9-link 'solution' whose toes are ideal springs: tau = -k theta per domain."""
    doms = domains_for('9link', sequence)
    p = Anthropometry.from_subject(1.83, 80.0, '9link')
    w = Walker(p)
    ir, il = w.index('r_mtp'), w.index('l_mtp')
    q, u, t = [], [], []
    t0 = 0.0
    for d, T in enumerate(durations):
        qd = np.tile(w.standing_pose()[:, None], (1, M))
        qd[0] += np.linspace(0, 0.1, M) + 0.1 * d
        theta_r = np.linspace(0.05, 0.3, M) if d else np.zeros(M)   # D1: toe flat
        theta_l = np.linspace(0.1, 0.2, M)
        qd[ir], qd[il] = theta_r, theta_l
        ud = np.zeros((w.nu, M))
        ud[ir - 3], ud[il - 3] = -k_right[d] * theta_r, -k_left[d] * theta_l
        q.append(qd)
        u.append(ud)
        t.append(t0 + np.linspace(0, T, M))
        t0 += T
    zeros = [np.zeros_like(a) for a in q]
    traj = Trajectory(t, q, zeros, zeros, u, [np.zeros((d.n_constraints, M)) for d in doms],
                      np.array(durations))
    stats = {'success': True, 'status': 'Solve_Succeeded', 'iterations': 1,
             'solve_time_s': 0.1, 'cost': 0.5}
    sol = StepSolution('9link', p, traj, stats, [d.name for d in doms],
                       list(w.coord_names), '')
    return sol, w


@pytest.fixture
def sched():
    k_r = [10.0, 20.0, 5.0, 30.0, 1.04 / DEG]
    k_l = [7.0, 9.0, 1.0, 1.0, 1.0]
    sol, w = _synthetic(k_r, k_l)
    return build_schedule(sol, w, 'abc', load_springs(SPRINGS), damping=0.1), k_r, k_l


def test_setpoints_per_domain_and_push_off(sched):
    s, k_r, _ = sched
    assert [sp.name for sp in s.setpoints] == [d.name for d in domains_for('9link')]
    # D1: the stance toe is held flat, its -tau/theta undefined: the neighbour's value is sent
    assert not s.setpoints[0].defined and s.setpoints[0].held_flat
    assert s.setpoints[0].stiffness_nm_per_rad == pytest.approx(k_r[1])
    assert not any(sp.held_flat for sp in s.setpoints[1:])
    for sp, k in zip(s.setpoints[1:], k_r[1:]):
        assert sp.defined and sp.stiffness_nm_per_rad == pytest.approx(k)
    assert s.push_off_nm_per_rad == pytest.approx(1.04 / DEG)
    assert s.spring.name == '3.5T'                    # the paper: 0.98 chosen for 1.04
    assert s.setpoints[0].phase_start == 0 and s.setpoints[-1].phase_end == pytest.approx(1)
    assert s.setpoints[1].phase_start == pytest.approx(0.2 / 0.7)
    # never NaN or negative: D1 (toe angle 0) carries its setpoint
    assert np.isfinite(s.profile_stiffness).all() and (s.profile_stiffness >= 0).all()
    assert s.profile_stiffness[:5] == pytest.approx([k_r[1]] * 5)
    assert s.profile_stiffness[6] == pytest.approx(k_r[1])


def test_lookups_by_phase_domain_event(sched):
    s, _, _ = sched
    assert s.by_phase(0.0).index == 0 and s.by_phase(0.999).index == 4
    assert s.by_phase(0.2 / 0.7 + 1e-9).index == 1
    for bad in (1.0, -0.1, float('nan')):
        with pytest.raises(LookupError):
            s.by_phase(bad)
    with pytest.raises(LookupError):
        s.by_domain(5)
    cases = {'LTO': 0, 'RTO': 0, 'toe_off': 0, 'right_heel_off': 1, 'heel_off': 1, 'LHO': 1,
             'heel_strike': 2, 'left_heel_strike': 2, 'RHS': 2, 'foot_flat': 3, 'LTS': 3,
             'toe_joint_off': 4, 'RTJO': 4, 'l_toe_joint_off': 4}
    for ev, idx in cases.items():
        assert s.by_event(ev).index == idx, ev
    with pytest.raises(LookupError):
        s.by_event('jump')
    # live gait events: side 0 left / 1 right, GaitEvent type codes
    assert s.by_gait_event(1, 2).index == 1          # right heel off
    assert s.by_gait_event(0, 0).index == 2          # left heel strike
    with pytest.raises(LookupError):
        s.by_gait_event(3, 0)


def test_impedance_states_pool_the_right_domains(sched):
    s, k_r, k_l = sched
    imp = {st.name: st for st in s.impedance}
    assert list(imp) == ['early_stance', 'late_stance', 'early_swing', 'late_swing']
    # toe flat in D1: pooled slope undefined, the D1 setpoint is sent
    assert imp['early_stance'].stiffness_nm_per_rad == pytest.approx(k_r[1])
    # late stance pools D2..D5 by least squares: lies within the domain values
    ks = imp['late_stance'].stiffness_nm_per_rad
    assert min(k_r[1:]) < ks < max(k_r[1:])
    assert imp['early_swing'].stiffness_nm_per_rad == pytest.approx(k_l[0])
    assert imp['late_swing'].stiffness_nm_per_rad == pytest.approx(k_l[1])
    assert all(st.damping_nm_s_per_rad == 0.1 for st in s.impedance)


def test_another_sequence_keeps_its_own_domain_order():
    """ho-after-lhs (LTO_LHS, LHS_RHO, RHO_LTS, LTS_RTJO, RTJO_RTO): setpoints, event
    lookups and the impedance states follow that order, not the paper's."""
    k_r = [10.0, 20.0, 5.0, 30.0, 40.0]
    k_l = [7.0, 9.0, 1.0, 1.0, 1.0]
    sol, w = _synthetic(k_r, k_l, sequence='ho-after-lhs')
    s = build_schedule(sol, w, 'abc', load_springs(SPRINGS))
    assert s.sequence == 'ho-after-lhs'
    assert [sp.name for sp in s.setpoints] == ['LTO_LHS', 'LHS_RHO', 'RHO_LTS', 'LTS_RTJO',
                                               'RTJO_RTO']
    assert s.by_event('heel_off').name == 'RHO_LTS'
    assert s.by_event('left_heel_strike').name == 'LHS_RHO'
    assert s.by_gait_event(1, 2).name == 'RHO_LTS'          # right heel-off (type 2)
    imp = {st.name: st for st in s.impedance}
    # early stance: flat foot up to heel-off (domains 0-1; the toe moves only in domain 1)
    assert imp['early_stance'].stiffness_nm_per_rad == pytest.approx(k_r[1])
    assert imp['early_stance'].phase_end == pytest.approx(s.setpoints[1].phase_end)
    assert min(k_r[2:]) < imp['late_stance'].stiffness_nm_per_rad < max(k_r[2:])
    assert imp['late_stance'].phase_start == pytest.approx(s.setpoints[2].phase_start)
    # the swing ends at LHS, inside domain 0: one swing domain split into two halves
    assert imp['early_swing'].stiffness_nm_per_rad == pytest.approx(k_l[0])
    assert imp['late_swing'].stiffness_nm_per_rad == pytest.approx(k_l[0])
    assert imp['early_swing'].phase_end == pytest.approx(imp['late_swing'].phase_start)
    assert imp['late_swing'].phase_end == pytest.approx(s.setpoints[0].phase_end)


def test_spring_catalogue_and_recommendation(tmp_path):
    springs = load_springs(SPRINGS)
    assert [sp.name for sp in springs] == ['2T', '3.5T', '5T']
    assert springs[1].stiffness_nm_per_rad == pytest.approx(0.98 / DEG)
    assert recommend_spring(springs, 0.7 / DEG).name == '2T'
    assert recommend_spring(springs, 1.3 / DEG).name == '5T'
    assert recommend_spring(springs, math.nan) is None
    bad = tmp_path / 'bad.yaml'
    from toe_opt.errors import SpringCatalogueError
    for text, why in (('springs:\n  - {name: x, stiffness_nm_per_deg: -1}\n', 'must be > 0'),
                      ('springs: [\n', 'spring catalogue'),           # malformed YAML
                      ('root:x:0:0:root:/root:/bin/bash\n', 'non-empty list'),
                      ('springs:\n  - {name: x}\n', 'needs name and stiffness'),
                      ('springs:\n  - {name: x, stiffness_nm_per_deg: soft}\n', 'entry 1')):
        bad.write_text(text)
        with pytest.raises(SpringCatalogueError, match=why):
            load_springs(str(bad))
    with pytest.raises(SpringCatalogueError, match='No such file'):
        load_springs(str(tmp_path / 'nope.yaml'))


def test_a_schedule_says_whether_its_solution_was_verified():
    sol, w = _synthetic([1.0] * 5, [1.0] * 5)
    springs = load_springs(SPRINGS)
    s = build_schedule(sol, w, 'abc', springs)
    assert not s.verified and s.verification == 'never checked'
    # the synthetic 'solution' breaks every law of motion: the real check says so
    sol.verify()
    s = build_schedule(sol, w, 'abc', springs)
    assert not s.verified and s.verification.startswith('NOT verified: ')
    assert 'momentum balance' in s.verification
    sol.verification = dict(sol.verification, verified=True)
    assert build_schedule(sol, w, 'abc', springs).verification == 'verified'


def test_negative_identified_stiffness_is_never_sent():
    """An actuated toe whose torque pushes with the deflection (-tau/theta < 0) in a domain:
    that domain is marked undefined and sent its nearest defined neighbour's value."""
    k_r = [10.0, 20.0, -5.0, 30.0, 40.0]
    sol, w = _synthetic(k_r, [1.0] * 5)
    s = build_schedule(sol, w, 'abc', load_springs(SPRINGS))
    sp = s.setpoints[2]
    assert not sp.defined and sp.stiffness_nm_per_rad == pytest.approx(20.0)   # earlier wins
    assert all(math.isfinite(p.stiffness_nm_per_rad) and p.stiffness_nm_per_rad >= 0
               for p in s.setpoints)
    assert (s.profile_stiffness >= 0).all() and np.isfinite(s.profile_stiffness).all()
    assert all(st.stiffness_nm_per_rad >= 0 for st in s.impedance)


def test_spring_model_setpoints_are_the_optimised_k():
    """Per-domain toe model: the setpoints are the decision variables k_n, all defined (the
    flat D1 too: there k_1 acts on the swinging toe)."""
    k = [3.0, 0.0, 0.0, 2.0, 50.0]
    sol, w = _synthetic(k, k)
    sol.traj.stiffness = np.array(k)
    sol.options = {'toe': 'per-domain'}
    s = build_schedule(sol, w, 'abc', load_springs(SPRINGS))
    assert [sp.stiffness_nm_per_rad for sp in s.setpoints] == k
    assert all(sp.defined for sp in s.setpoints) and s.setpoints[0].held_flat
    assert s.toe_model == 'per-domain'
    # a verified passive k* picks the spring; without one the push-off value does
    passive, _ = _synthetic([1.0 / DEG] * 5, [1.0 / DEG] * 5)
    passive.traj.stiffness = np.array([1.45 / DEG])
    passive.options = {'toe': 'passive'}
    passive.verification = {'verified': True, 'checks': [], 'details': {}}
    s2 = build_schedule(sol, w, 'abc', load_springs(SPRINGS), passive=passive)
    assert s2.passive_verified and s2.passive_nm_per_rad == pytest.approx(1.45 / DEG)
    assert s2.spring.name == '5T'
    passive.verification = {'verified': False, 'checks': [], 'details': {}}
    s3 = build_schedule(sol, w, 'abc', load_springs(SPRINGS), passive=passive)
    assert not s3.passive_verified and math.isnan(s3.passive_nm_per_rad)
    assert s3.spring.name == '3.5T'          # push-off k = 50 N m/rad = 0.87 Nm/deg
