"""The model study: contact sequences, speed matching, objectives per distance, scoreboard, CLI."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from toe_opt.collocation.hermite_simpson import simpson_weights
from toe_opt.collocation.transcription import SolveOptions, StepProblem
from toe_opt.event_codes import closing_events, domain_walk, opening_codes
from toe_opt.model.anthropometry import Anthropometry
from toe_opt.model.gait_domains import (closing_index, domains_for, event_order, sequence_named,
                                        sequences_for)
from toe_opt.model.walker import Walker
from toe_opt.solutions.reference import load_reference
from toe_opt.solutions.solution import StepSolution, is_push_off
from toe_opt.tuning.model_study import active_bounds, collapsed_domains
from toe_opt.tuning.variants import VARIANTS

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STUDY = os.path.join(REPO, 'tests', 'fixtures', 'toe_experiment')   # = the shared copy


@pytest.mark.parametrize('seq', sequences_for('9link'))
def test_every_sequence_is_a_chain_of_the_same_events(seq):
    doms = domains_for('9link', seq)
    assert sequence_named('9link', [d.name for d in doms]) == seq
    # the toe strike is the other foot's (LTS), or, where the step opens before it, this
    # foot's own (RTS: the other foot's one step earlier, under the leg swap)
    events = event_order(doms)                  # events at one instant: both, in order
    own_ts = 'RTS' in events
    ts = 'RTS' if own_ts else 'LTS'
    assert sorted(events) == sorted(['RHO', 'LHS', ts, 'RTJO', 'RTO'])
    opening = ['LTO'] + [d.event for d in doms[:-1]]
    assert [d.name for d in doms] == [f'{a}_{d.event}' for a, d in zip(opening, doms)]
    assert len(set(opening_codes([d.name for d in doms]).values())) == len(doms)
    # contacts follow the events: a point is held from its strike until its release
    for d, dom in enumerate(doms):
        held = {(c.side, c.point) for c in dom.contacts}
        before = event_order(doms[:d])
        assert (('r', 'heel') in held) == ('RHO' not in before), dom.name
        assert (('l', 'heel') in held) == ('LHS' in before), dom.name
        assert (('l', 'toe') in held) == ('LTS' in before), dom.name
        forefoot_down = not own_ts or 'RTS' in before
        assert (('r', 'mtp') in held) == (forefoot_down and 'RTJO' not in before), dom.name
        assert (('r', 'toe') in held) == forefoot_down, dom.name
        assert dom.impact == any(e in ('LHS', 'LTS', 'RTS') for e in dom.events)
        assert closing_events(dom.name) == dom.events
        # a point touching down is a point of the next domain, and only the impact's
        assert {(s, pt) for s, pt in dom.new_contacts} <= (
            {(c.side, c.point) for c in doms[d + 1].contacts} if d + 1 < len(doms) else set())
    assert doms[-1].name.endswith('_RTO') and 'RTJO' in event_order(doms[:-1])
    assert is_push_off(doms[-1].name) and not any(is_push_off(d.name) for d in doms[:-1])


def test_events_at_one_instant_open_one_domain():
    names = [d.name for d in domains_for('9link', 'coincident')]
    assert names == ['LTO_RHO+LHS', 'RHO+LHS_LTS+RTJO', 'LTS+RTJO_RTO']
    codes = opening_codes(names)
    # on a person the heel rises before the other heel strikes: either opens the domain
    assert codes['RHO'] == codes['LHS'] == codes['LHO'] == codes['RHS'] == 1
    assert codes['LTS'] == codes['RTJO'] == 2 and codes['LTO'] == 0
    walk = domain_walk(names, [(0.0, 'left', 'toe_off'), (0.30, 'right', 'heel_off'),
                               (0.35, 'left', 'heel_strike'), (0.55, 'right', 'toe_joint_off'),
                               (0.58, 'left', 'foot_flat'), (0.70, 'right', 'toe_off')])
    assert walk == [(0.0, names[0]), (0.30, names[1]), (0.55, names[2]), (0.70, names[0])]
    assert closing_index(names, 'LHS') == closing_index(names, 'RHO') == 0
    with pytest.raises(ValueError, match='ends with RTS'):
        closing_index(names, 'RTS')


def test_unknown_sequences_and_domain_lists_are_refused():
    with pytest.raises(ValueError, match='unknown contact sequence'):
        domains_for('9link', 'moonwalk')
    with pytest.raises(ValueError, match='no contact sequence'):
        sequence_named('9link', ['LTO_RHO'])
    assert sequences_for('7link') == ('paper',)


def test_the_real_trials_sequence_ships_verified_references():
    # ts-after-to: the order the shared real trial walks; its own passive reference answers
    # the nominal subject and seeds that sequence (a resequenced start takes hundreds of
    # iterations); it walks its sequence with the stance foot on its heel alone first
    from toe_opt.solutions.reference import reference_path
    assert reference_path('9link', 'passive', 'ts-after-to').endswith(
        '9link-passive-ts-after-to.json')
    assert reference_path('9link', 'passive') == reference_path('9link', 'passive', 'paper')
    for toe in ('passive',):
        ref = load_reference('9link', toe, 'ts-after-to')
        assert ref is not None and ref.sequence == 'ts-after-to' and ref.toe_model == toe
        assert ref.stats['success'] and ref.verified
        assert ref.domains[0].name == 'LTO_RTS' and \
            [(c.side, c.point) for c in ref.domains[0].contacts] == [('r', 'heel')]
    paper = load_reference('9link', 'passive')
    assert load_reference('9link', 'passive', 'ts-after-to').stats['cost'] < \
        paper.stats['cost']                          # README: 1.906 against 2.245


def test_variants_state_their_reasons():
    names = [v.name for v in VARIANTS]
    assert names[0] == 'paper' and len(set(names)) == len(names)
    assert all(len(v.reason) > 40 for v in VARIANTS)


@pytest.fixture(scope='module')
def speed_solution():
    """A coarse (7-point) speed-matched, per-distance 9-link solve at 0.98 Nm/deg."""
    p = Anthropometry.from_subject(1.83, 80, '9link')
    pb = StepProblem(p, SolveOptions(nodes_per_domain=7, toe='passive', max_iter=400,
                                     speed_matched=True, objective='effort-per-distance'))
    pb.fix_stiffness(0.98 * 180 / math.pi)
    pb.match_speed(1.2)
    ref = load_reference('9link', 'passive')
    pb.warm_start(ref.traj, ref.params, dual=False)
    traj, stats = pb.solve()
    return pb, StepSolution.from_problem(pb, traj, stats, verify=False)


def test_speed_is_matched_and_the_cost_is_effort_per_metre(speed_solution):
    pb, sol = speed_solution
    assert sol.stats['success'], sol.stats['status']
    w = Walker(sol.params)
    L, T = sol.step_length_m(w), sol.step_time_s
    assert L / T == pytest.approx(1.2, abs=1e-5)
    # effort recomputed from the stored torques (Simpson over each domain; the passive toe's
    # spring torque is not charged), per metre
    mg = sol.params.total_mass * 9.81
    actuated = [i - 3 for i, n in enumerate(sol.coord_names) if i >= 3 and 'mtp' not in n]
    effort = 0.0
    for u, Td in zip(sol.traj.u, sol.traj.durations):
        K = (u.shape[1] - 1) // 2
        effort += Td / K * float(np.sum(simpson_weights(u.shape[1])
                                        * np.sum(u[actuated] ** 2, 0))) / mg
    assert sol.stats['cost'] == pytest.approx(effort / L, rel=1e-3)
    b = pb.gait_bounds()
    assert (b['step_time_min_s'], b['step_time_max_s']) == (0.3, 1.5)
    assert not [a for a in active_bounds(sol, w) if 'travel' in a or 'step time' in a]


def _coarse_speed_solve(max_iter: int, **objective):
    """A 5-point passive-toe step at 1.1 m/s and 0.98 Nm/deg, started from the shipped
    reference: the walker, the iterate, its stats, the muscle rows (u), m g and the travel."""
    p = Anthropometry.from_subject(1.83, 80, '9link')
    opt = SolveOptions(nodes_per_domain=5, toe='passive', max_iter=max_iter,
                       speed_matched=True, **objective)
    pb = StepProblem(p, opt)
    pb.fix_stiffness(0.98 * 180 / math.pi)
    pb.match_speed(1.1)
    ref = load_reference('9link', 'passive')
    pb.warm_start(ref.traj, ref.params, dual=False)
    traj, stats = pb.solve()
    names = list(ref.coord_names)
    muscles = [i - 3 for i, n in enumerate(names) if i >= 3 and 'mtp' not in n]
    walker = Walker(p)
    L = float(walker.com(traj.q[-1][:, -1])[0] - walker.com(traj.q[0][:, 0])[0])
    return walker, traj, stats, muscles, p.total_mass * 9.81, L


def _effort(traj, rows, mg) -> float:
    """Sum u^2 dt / m g over ``rows`` by Simpson's rule, domain by domain."""
    return sum((Td / ((u.shape[1] - 1) // 2)) * float(
        np.sum(simpson_weights(u.shape[1]) * np.sum(u[rows] ** 2, 0))) / mg
        for u, Td in zip(traj.u, traj.durations))


def test_the_work_cost_charges_the_muscles_only_and_braking_at_its_ratio():
    """(effort + w x work) / L recomputed from the iterate's torques and rates: the passive
    toe's spring is not charged (its power is not muscle work), negative work at its
    ratio. Charging the spring's release as work penalised every spring against the locked
    toe."""
    from toe_opt.collocation.effort import WORK_SMOOTHING
    walker, traj, stats, muscles, mg, L = _coarse_speed_solve(
        3, objective='effort+work-per-distance', work_weight=10.0, negative_work_ratio=0.21)
    toes = [r for r in range(len(traj.u[0])) if r not in muscles]
    work = spring = 0.0
    for u, dq, Td in zip(traj.u, traj.dq, traj.durations):
        K = (u.shape[1] - 1) // 2
        w = simpson_weights(u.shape[1])
        power = u[muscles] * dq[[3 + r for r in muscles]] / (0.1 * mg)     # in 0.1 m g
        pos = 0.5 * (power + np.sqrt(power ** 2 + WORK_SMOOTHING ** 2))
        work += 0.1 * Td / K * float(np.sum(w * np.sum(pos + 0.21 * (pos - power), 0)))
        spring += Td / K * float(np.sum(w * np.sum(np.maximum(
            u[toes] * dq[[3 + r for r in toes]], 0.0), 0))) / mg
    assert spring > 1e-3 * work                  # the spring does work: the test can tell
    assert stats['cost'] == pytest.approx((_effort(traj, muscles, mg) + 10.0 * work) / L,
                                          rel=1e-6)
    assert stats['charged_work_per_weight_m'] == pytest.approx(work, rel=1e-6)


def test_the_excitation_cost_adds_the_torque_rate_and_keeps_torques_continuous():
    """effort + tau^2 x the integral of (du/dt)^2, recomputed from the solution's muscle
    torques by Gauss quadrature of each interval's quadratic; and the muscle torques do not
    jump between domains or across the step's wrap (the legs swapped)."""
    tau = 0.03
    walker, traj, stats, muscles, mg, L = _coarse_speed_solve(
        200, objective='effort-per-distance', torque_rate_time_s=tau)
    assert stats['success']                         # about 75 iterations, 3 s
    rate = 0.0
    for u, Td in zip(traj.u, traj.durations):
        K = (u.shape[1] - 1) // 2
        h = Td / K
        for k in range(K):
            a, m, b = u[muscles, 2 * k], u[muscles, 2 * k + 1], u[muscles, 2 * k + 2]
            for s, w in zip(*np.polynomial.legendre.leggauss(5)):
                x = (s + 1) / 2
                du = ((4 * x - 3) * a + (4 - 8 * x) * m + (4 * x - 1) * b) / h
                rate += w / 2 * h * float(np.sum(du ** 2)) / mg
    effort = _effort(traj, muscles, mg)
    assert rate * tau ** 2 > 1e-3 * effort         # the term is there: the test can tell
    assert stats['cost'] == pytest.approx((effort + tau ** 2 * rate) / L, rel=1e-6)
    R = walker.relabel()[3:, 3:]
    jumps = [traj.u[d + 1][muscles, 0] - traj.u[d][muscles, -1] for d in range(len(traj.u) - 1)]
    jumps.append(traj.u[0][muscles, 0] - (R @ traj.u[-1][:, -1])[muscles])
    assert max(float(np.max(np.abs(j))) for j in jumps) <= \
        0.1 * mg * stats['max_constraint_violation'] + 1e-6
    ref = load_reference('9link', 'passive')
    big = max(float(np.max(np.abs(ref.traj.u[d + 1][muscles, 0] - ref.traj.u[d][muscles, -1])))
              for d in range(len(ref.traj.u) - 1))
    assert big > 1.0               # the reference (the paper's effort) jumps: the rows bind


def test_the_force_time_effort_is_the_smoothed_absolute_torque():
    """sum |u| dt / m g per metre (|u| smoothed at ABS_SMOOTHING_NM), recomputed from the
    iterate's muscle torques; an unknown norm is refused."""
    from toe_opt.collocation.effort import ABS_SMOOTHING_NM, effort_integrand
    walker, traj, stats, muscles, mg, L = _coarse_speed_solve(
        3, objective='effort-per-distance', effort_norm='absolute')
    s = ABS_SMOOTHING_NM
    effort = sum(Td / ((u.shape[1] - 1) // 2) * float(np.sum(simpson_weights(u.shape[1]) * np.sum(
        np.sqrt(u[muscles] ** 2 + s ** 2) - s, 0))) / mg for u, Td in zip(traj.u, traj.durations))
    assert stats['cost'] == pytest.approx(effort / L, rel=1e-6)
    assert abs(effort - _effort(traj, muscles, mg)) > 0.1 * effort     # not the squared one
    with pytest.raises(ValueError, match='effort norm'):
        effort_integrand(np.ones((2, 3)), 'cubed')


def test_a_saved_solution_keeps_its_speed_and_gait_bounds(speed_solution, tmp_path):
    pb, sol = speed_solution
    w = Walker(sol.params)
    sol.save(str(tmp_path / 's.json'), w)
    back = StepSolution.load(str(tmp_path / 's.json'))
    assert back.stats['speed_target_m_s'] == 1.2 and sol.stats['speed_target_m_s'] == 1.2
    assert back.stats['gait_bounds'] == pb.gait_bounds()
    assert back.active_bounds(w) == sol.active_bounds(w)
    assert json.loads((tmp_path / 's.json').read_text())['sequence'] == 'paper'


def test_match_speed_needs_the_option_and_a_sane_speed():
    p = Anthropometry.from_subject(1.83, 80, '7link')
    pb = StepProblem(p, SolveOptions(nodes_per_domain=3))
    with pytest.raises(ValueError, match='speed_matched'):
        pb.match_speed(1.1)
    assert pb.speed_target is None


def test_collapsed_domains_are_the_ones_on_their_minimum(speed_solution):
    _, sol = speed_solution
    low = sol.options['min_domain_time_s']
    expect = [n for n, T in zip(sol.domain_names, sol.traj.durations) if T <= low + 1e-3]
    assert collapsed_domains(sol) == expect


def test_scoreboard_errors_and_agreement():
    from toe_study.model_comparison import (group_means, preference_ranking, scoreboard,
                                            study_speeds, trend_agrees)
    from toe_study.study_data import load_study
    study = load_study(STUDY)
    means = group_means(study)['Total']
    conds = ('0', '0.56', '0.98', '1.4', 'inf')
    points = [{'condition': c, 'stance_pct_gait_cycle': means['stance_pct_gait_cycle'][i] + 1,
               'stance_time_s': 0.7, 'heel_off_pct_gait_cycle': 50.0 + i,
               'step_length_m': None if c == 'inf' else 0.7, 'peak_toe_angle_deg': 20.0 - i,
               'cost': 3.0 - 0.1 * i} for i, c in enumerate(conds)]
    rows = {(r['quantity'], r['group']): r for r in scoreboard(points, study)}
    st = rows[('stance_pct_gait_cycle', 'Total')]
    assert st['error'] == pytest.approx([1.0] * 5)
    assert st['model_rho'] == pytest.approx(st['study_rho'])
    assert rows[('stance_time_s', 'Total')]['model_rho'] is None       # constant: no trend
    assert not rows[('stance_time_s', 'Total')]['agree']
    assert rows[('step_length_m', 'Group 1')]['error'][-1] is None
    assert ('peak_toe_angle_deg', 'Total') not in rows                 # no data_dir given
    assert trend_agrees(0.6, 0.9) and not trend_agrees(0.4, 0.9) and not trend_agrees(-0.6, 0.9)
    rank = {r['group']: r for r in preference_ranking(points, study)}['Total']
    assert rank['model_ranking'] == ['inf', '1.4', '0.98', '0.56', '0']
    assert rank['model_first'] == 'inf'
    speeds = study_speeds(study)
    assert all(0.9 < v < 1.3 for v in speeds.values())


def test_cli_refuses_bad_arguments_in_one_line():
    r = subprocess.run([sys.executable, '-m', 'toe_opt.model_study_cli', '--conditions', '7'],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.strip().startswith('model_study: error: --conditions')
    assert len(r.stderr.strip().splitlines()) == 1
    r = subprocess.run([sys.executable, '-m', 'toe_opt.model_study_cli', '--variants',
                        'speed-effort'], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and 'needs --study DIR or --speed' in r.stderr
    r = subprocess.run([sys.executable, '-m', 'toe_opt.model_study_cli', '--per-subject',
                        '--variants', 'paper'], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and '--per-subject needs --study DIR' in r.stderr
    r = subprocess.run([sys.executable, '-m', 'toe_opt.model_study_cli', '--per-subject',
                        '--study', STUDY, '--sequence', 'moonwalk'],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "--sequence: unknown 'moonwalk'" in r.stderr
    assert 'coincident' in r.stderr and len(r.stderr.strip().splitlines()) == 1
    for args, msg in ((['--sequences', 'paper,moonwalk'], "--sequences: unknown ['moonwalk']"),
                      (['--max-wall-time', '-1'], '--max-wall-time: seconds >= 0'),
                      (['--max-iter', '0'], '--max-iter: at least 1'),
                      (['--variants', 'paper', '--sequences', 'coincident'],
                       '--sequences: variant paper tries none of coincident')):
        r = subprocess.run([sys.executable, '-m', 'toe_opt.model_study_cli', *args],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and msg in r.stderr, r.stderr


def test_per_subject_conditions_default_to_the_springs_and_take_all_five(monkeypatch):
    """--per-subject solves 0.56, 0.98 and 1.4 unless told otherwise; named in full, all
    five conditions are kept (they used to fall back to the three springs)."""
    from toe_opt import model_study_cli
    seen = []
    monkeypatch.setattr(model_study_cli, 'per_subject',
                        lambda args, *rest: seen.append(args.conditions) or 0)
    base = ['--per-subject', '--study', STUDY, '--variants', 'speed-effort']
    assert model_study_cli.main(base) == 0
    assert model_study_cli.main(base + ['--conditions', 'inf,0,0.56,0.98,1.4']) == 0
    assert model_study_cli.main(base + ['--conditions', '0.98']) == 0
    assert seen == ['0.56,0.98,1.4', '0,0.56,0.98,1.4,inf', '0.98']


class _StubSequence:
    """Stands in for the per-subject run's StudySequence: no NLP, only its name."""

    def __init__(self, params, variant, sequence, *a, **k):
        self.spring = self.locked = self
        self.sequence, self.params = sequence, params

    def set_subject(self, params):
        pass


def _stub_solves(monkeypatch, first, k_star=None):
    """run_subjects with StudySequence, _first (``first``) and _k_star stubbed."""
    from types import SimpleNamespace
    from toe_opt.tuning import subject_study
    monkeypatch.setattr(subject_study, '_Sequence', _StubSequence)
    monkeypatch.setattr(subject_study, '_first', first)
    monkeypatch.setattr(subject_study, '_k_star', k_star or (
        lambda *a: SimpleNamespace(stats={'success': False}, verified=False)))
    return subject_study


@pytest.mark.parametrize('sequence', ['coincident', 'ho-after-lhs'])
def test_per_subject_starts_from_the_sequences_own_reference(monkeypatch, sequence):
    """The tallest subject's first condition starts from the sequence's shipped passive
    reference where there is one (coincident), else the paper sequence's (resequenced);
    the solver is stubbed: only the start is checked."""
    from toe_opt.tuning.variants import variant_named
    seeds = []

    def first(run, cond, speed, seed, log, same=False):
        seeds.append(seed.sequence)
        raise StopIteration
    subject_study = _stub_solves(monkeypatch, first)
    subj = subject_study.Subject(1, 1.80, 75.0, {'0.98': 1.1})
    with pytest.raises(StopIteration):
        subject_study.run_subjects([subj], variant_named('speed-effort'), SolveOptions(),
                                   lambda s: None, ('0.98',), sequence=sequence)
    assert seeds == [sequence if sequence == 'coincident' else 'paper']


def test_per_subject_failed_first_start_is_solved_again_from_the_paper_optimum(monkeypatch):
    """When the tallest subject's first condition does not converge from the coincident
    reference, it is solved in the paper sequence at the same body and speed and the
    coincident solve starts again from that optimum (the model study's borrowed start);
    the solver is stubbed: only the order of starts is checked."""
    from types import SimpleNamespace
    from toe_opt.tuning.variants import variant_named
    calls = []

    def first(run, cond, speed, seed, log, same=False):
        calls.append((run.sequence, seed.sequence))
        ok = len(calls) > 1
        return SimpleNamespace(sequence=run.sequence, stats={'success': ok, 'cost': 1.0},
                               verified=ok)

    def stop(*a):
        raise StopIteration
    subject_study = _stub_solves(monkeypatch, first, stop)
    subj = subject_study.Subject(1, 1.80, 75.0, {'0.98': 1.1})
    with pytest.raises(StopIteration):
        subject_study.run_subjects([subj], variant_named('speed-effort'), SolveOptions(),
                                   lambda s: None, ('0.98',), sequence='coincident')
    assert calls == [('coincident', 'coincident'), ('paper', 'paper'), ('coincident', 'paper')]


def test_per_subject_failed_condition_gets_a_start_from_its_solved_neighbour(monkeypatch):
    """A condition that failed (0.98 from the reference here) is solved once more from the
    same body's nearest solved condition, and counts when that converges and verifies; the
    next body then starts each condition from this one's (solver stubbed)."""
    from types import SimpleNamespace
    from toe_opt.tuning.variants import variant_named
    calls = []

    def first(run, cond, speed, seed, log, same=False):
        calls.append((cond, getattr(seed, 'tag', 'reference')))
        ok = len(calls) > 1
        return SimpleNamespace(tag=f'{cond} of {speed}', sequence='paper', options={},
                               stats={'success': ok, 'cost': float(cond)}, verified=ok)
    subject_study = _stub_solves(monkeypatch, first)
    subjects = [subject_study.Subject(1, 1.80, 75.0, {'0.98': 1.1, '1.4': 1.2}),
                subject_study.Subject(2, 1.70, 65.0, {'0.98': 1.3, '1.4': 1.4})]
    rows = subject_study.run_subjects(subjects, variant_named('speed-effort'), SolveOptions(),
                                      lambda s: None, ('0.98', '1.4'), sequence='paper')
    assert calls == [('0.98', 'reference'), ('1.4', 'reference'), ('0.98', '1.4 of 1.2'),
                     ('0.98', '0.98 of 1.1'), ('1.4', '0.98 of 1.3')]
    assert rows[0]['points']['0.98'] == {'cost': 0.98, 'converged': True, 'verified': True}
    assert rows[0]['recommended'] == '0.98' and rows[1]['recommended'] == '0.98'
    # a condition that failed from its solved neighbour is not started from it again
    calls.clear()

    def second_fails(run, cond, speed, seed, log, same=False):
        calls.append((cond, getattr(seed, 'tag', 'reference')))
        ok = len(calls) != 2
        return SimpleNamespace(tag=f'{cond} of {speed}', sequence='paper', options={},
                               stats={'success': ok, 'cost': float(cond)}, verified=ok)
    monkeypatch.setattr(subject_study, '_first', second_fails)
    rows = subject_study.run_subjects(subjects[:1], variant_named('speed-effort'),
                                      SolveOptions(), lambda s: None, ('0.98', '1.4'),
                                      sequence='paper')
    assert calls == [('0.98', 'reference'), ('1.4', '0.98 of 1.1')]
    assert rows[0]['recommended'] is None and rows[0]['cheapest_verified'] == '0.98'


def test_per_subject_spread_says_why_recommendations_agree():
    from toe_opt.tuning.subject_study import recommendation_spread

    def row(n, a, b, k):
        return {'subject': n, 'points': {
            '0.56': {'cost': a, 'converged': True, 'verified': True},
            '0.98': {'cost': b, 'converged': True, 'verified': b is not None}},
            'recommended': '0.56' if b is None or a < b else '0.98',
            'k_star_nm_per_deg': k}
    rows = [row(1, 2.0, 2.2, 0.3), row(2, 2.0, 1.9, None), row(3, 2.0, None, 0.5)]
    rows[2]['points']['0.98']['cost'] = 9.0
    s = recommendation_spread(rows)
    d = s['relative_cost_difference']['0.98 vs 0.56']
    assert d['n'] == 2 and d['min'] == pytest.approx(-0.05) and d['max'] == pytest.approx(0.1)
    assert s['k_star_nm_per_deg'] == {'min': 0.3, 'max': 0.5, 'n': 2}
    assert s['recommendations'] == ['0.56', '0.98']


def test_a_recommendation_needs_every_tested_condition_verified():
    from toe_opt.tuning.subject_study import recommendation
    ok = {'cost': 2.0, 'converged': True, 'verified': True}
    pts = {'0.56': ok, '0.98': dict(ok, cost=1.5), '1.4': dict(ok, cost=3.0)}
    assert recommendation(pts) == {'recommended': '0.98', 'cheapest_verified': '0.98'}
    pts['0.98'] = dict(pts['0.98'], verified=False)
    assert recommendation(pts) == {'recommended': None, 'cheapest_verified': '0.56'}


def test_subjects_come_with_their_own_measured_speeds():
    from toe_opt.tuning.subject_study import subjects_from_study
    from toe_study.study_data import load_study
    study = load_study(STUDY)
    subs = subjects_from_study(study, ('0.56', '1.4'))
    assert [s.subject for s in subs] == list(range(1, 21))
    st = study.spatiotemporal
    want = float(st[(st.subject == 7) & (st.condition == '1.4')].speed_m_s.iloc[0])
    assert subs[6].speeds_m_s['1.4'] == want and set(subs[6].speeds_m_s) == {'0.56', '1.4'}
    assert subs[6].height_m == float(study.subjects.set_index('subject').height_m[7])


def test_cli_writes_the_documented_json(tmp_path):
    out = tmp_path / 'ms.json'
    args = [sys.executable, '-m', 'toe_opt.model_study_cli', '--variants', 'paper',
            '--conditions', '0.98', '--nodes', '7', '--max-iter', '300',
            '--max-wall-time', '30', '--study', STUDY, '--cache', str(tmp_path / 'cache')]
    r = subprocess.run([*args, '--json', str(out)], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    assert '(cached)' not in r.stdout
    doc = json.loads(out.read_text())
    (v,) = doc['variants']
    assert v['name'] == 'paper' and v['reason']
    (p,) = v['points']
    for key in ('condition', 'verified', 'sequence', 'active_bounds', 'collapsed_domains',
                'cost', 'stance_pct_gait_cycle', 'heel_off_pct_gait_cycle', 'stance_time_s',
                'step_length_m', 'speed_m_s', 'peak_toe_angle_deg'):
        assert key in p
    assert p['condition'] == '0.98'
    assert set(p['sequences_tried']) == {'paper'}
    assert p['sequences_tried']['paper']['verification'].startswith(('verified', 'NOT verified'))
    assert p['verified'] == (p['sequence'] == 'paper')
    assert 'Xeon' in doc['machine'] or 'x' in doc['machine']
    # scored against the study: trends, ranking, joint curves, and the curves' figure
    assert {r['quantity'] for r in v['scoreboard']} >= {'stance_pct_gait_cycle',
                                                         'heel_off_pct_gait_cycle'}
    assert {(r['joint'], r['group']) for r in v['curve_scores']} == {
        (j, g) for j in ('hip', 'knee', 'ankle', 'toe') for g in ('Total', 'Group 1', 'Group 2')}
    if p['verified']:
        assert set(p['stance_curves_deg']) == {'hip', 'knee', 'ankle', 'toe'}
        hip = next(r for r in v['curve_scores'] if r['joint'] == 'hip' and r['group'] == 'Total')
        assert set(hip['per_condition']) == {'0.98'} and hip['mean_r2'] is not None
    png = tmp_path / 'ms_curves_paper.png'
    assert png.stat().st_size > 20000 and f'wrote {png}' in r.stdout
    assert 'hip curve' in r.stdout
    t = p['sequences_tried']['paper']
    assert (f"{'*' if p['verified'] else ' '} 0.98 paper" in r.stdout
            and f"converged {'y' if t['converged'] else 'n'}" in r.stdout)
    _rerun_takes_the_cached_solves(args, r.stdout, doc, tmp_path)


def _rerun_takes_the_cached_solves(args, first_stdout, doc, tmp_path):
    """The same command again: every converged solve comes from the cache (checked again),
    the others are solved again, and the points are the same; a damaged entry is moved
    aside with a note."""
    import re
    from toe_opt.tuning.study_cache import StudyCache
    out2 = tmp_path / 'ms2.json'
    r = subprocess.run([*args, '--json', str(out2)], capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stderr
    solve_line = re.compile(r'^  paper +paper +0\.98 Nm/deg +(\S+) .*cost (\S+)')
    first = [solve_line.match(x) for x in first_stdout.splitlines()]
    again = [(m, x) for m, x in ((solve_line.match(x), x) for x in r.stdout.splitlines()) if m]
    first = [m for m in first if m]
    assert first and len(again) == len(first)
    for a, (b, line) in zip(first, again):
        assert (a.group(1), a.group(2)) == (b.group(1), b.group(2))
        assert line.endswith('(cached)') == (a.group(1) == 'Solve_Succeeded'), line
    p1, p2 = (json.loads(f.read_text())['variants'][0]['points'][0] for f in (tmp_path / 'ms.json', out2))
    for key in ('verified', 'cost', 'stance_time_s', 'step_length_m', 'stance_curves_deg'):
        assert p1.get(key) == p2.get(key), key
    entries = sorted((tmp_path / 'cache').glob('*.json'))
    assert len(entries) == sum(1 for a in first if a.group(1) == 'Solve_Succeeded')
    if entries:
        entries[0].write_text('{"arrays": ')
        sol, note = StudyCache(str(tmp_path / 'cache')).load(entries[0].stem)
        assert sol is None and 'unreadable' in note and 'moved aside' in note
        assert not entries[0].exists() and (tmp_path / 'cache' / (entries[0].name + '.corrupt')).exists()


def test_every_tried_sequence_is_printed_with_its_verdict_and_mesh():
    from toe_opt.model_study_text import tried_lines
    pts = [{'condition': '0', 'sequence': 'paper', 'sequences_tried': {
                'paper': {'cost': 9.68531, 'converged': True, 'verified': True,
                          'nodes_per_domain': 11, 'domain_points': [31, 3, 11, 3, 7]},
                'coincident': {'cost': 6.39, 'converged': True, 'verified': False,
                               'nodes_per_domain': 19, 'domain_points': []}}},
           {'condition': 'inf', 'sequence': None, 'sequences_tried': {
                'paper': {'cost': 2.9985, 'converged': False, 'verified': False,
                          'nodes_per_domain': 11, 'domain_points': []}}}]
    lines = tried_lines(pts)
    assert lines == [
        '  *    0 paper           9.6853 converged y verified y  points [31, 3, 11, 3, 7]',
        '       0 coincident      6.3900 converged y verified n  points 19',
        '     inf paper           2.9985 converged n verified n  points 11']


@pytest.mark.parametrize('seq', sequences_for('9link'))
def test_the_locked_toe_drops_the_repeated_contact_of_a_flat_foot(seq):
    free, locked = domains_for('9link', seq), domains_for('9link', seq, locked=True)
    assert [d.name for d in free] == [d.name for d in locked]
    for f, lk in zip(free, locked):
        held = {(c.side, c.point) for c in lk.contacts}
        for side in f.flat_feet():
            assert (side, 'heel') in held and (side, 'toe') in held
            assert (side, 'mtp') not in held
        for side in ('r', 'l'):
            pts = {c.point for c in f.contacts if c.side == side}
            if 'mtp' in pts and 'heel' not in pts:      # on MTP and tip: the tip alone
                assert [(c.point, c.axes) for c in lk.contacts if c.side == side] == \
                    [('toe', 'xz')]
            elif 'mtp' not in pts:
                assert [c for c in lk.contacts if c.side == side] == \
                    [c for c in f.contacts if c.side == side]
        assert all(pt != 'mtp' or (s, 'heel') not in held for s, pt in lk.new_contacts)
    assert domains_for('7link', 'paper', locked=True) == domains_for('7link')


def test_the_locked_toe_is_held_and_its_torque_not_charged():
    from toe_opt.model.toe_models import ToeJoint
    import casadi as ca
    names = Walker(Anthropometry.from_subject(1.8, 75, '9link')).coord_names
    ti = ca.Opti()
    toe = ToeJoint('locked', names, 5, ti, ti.parameter(2), 1.0)
    assert not toe.spring
    nu = len(names) - 3
    assert sorted(set(range(nu)) - set(toe.charged(nu))) == sorted(toe.rows.values())
    assert ToeJoint('actuated', names, 5, ca.Opti(), None, 1.0).charged(nu) == list(range(nu))


def test_the_work_objective_is_effort_plus_positive_work_per_metre():
    """At the initial guess (no solve): the NLP's cost against the same sum from the arrays
    (the muscles' positive work: the passive toe's spring is not charged)."""
    p = Anthropometry.from_subject(1.83, 80, '9link')
    opt = SolveOptions(nodes_per_domain=5, toe='passive', speed_matched=True,
                       objective='effort+work-per-distance', work_weight=100.0)
    pb = StepProblem(p, opt)
    pb.fix_stiffness(50.0)
    pb.match_speed(1.1)
    ref = load_reference('9link', 'passive')
    pb.warm_start(ref.traj, ref.params, dual=False)
    out = [np.array(v) for v in pb._unpack(pb._x0, pb.parameter_values)]
    nd = len(pb.domains)
    mg = p.total_mass * 9.81
    rows = [i - 3 for i, n in enumerate(pb.walker.coord_names) if i >= 3 and 'mtp' not in n]
    effort = work = 0.0
    for d in range(nd):
        q, dq, ddq, u, f, T, g = out[7 * d:7 * d + 7]
        w = simpson_weights(q.shape[1]) * T.item() / ((q.shape[1] - 1) // 2)
        effort += float(np.sum(w * np.sum(u[rows] ** 2, 0))) / mg
        power = u[rows] * dq[[3 + r for r in rows]]     # the muscles' joints [W], no spring
        work += float(np.sum(w * np.sum(np.maximum(power, 0.0), 0))) / mg
    walker = Walker(p)
    q0, qe = out[0][:, 0], out[7 * (nd - 1)][:, -1]
    L = float(walker.com(qe)[0] - walker.com(q0)[0])
    assert out[-4].item() == pytest.approx(work, rel=2e-3)
    assert out[-2].item() == pytest.approx((effort + 100.0 * work) / L, rel=2e-3)
    assert work > 0.005 * effort                # the work term is not negligible here


def test_a_failed_condition_restarts_from_its_nearest_solved_neighbour():
    from toe_opt.tuning.model_study import _nearest
    assert _nearest('0.98', {'1.4': 1, '0.56': 1}) == '1.4'
    assert _nearest('0', {'0.56': 1, 'inf': 1}) == '0.56'
    assert _nearest('inf', {'0.56': 1}) == '0.56'
    assert _nearest('0.98', {}) is None


def test_a_request_names_its_speed_and_sequence_in_its_key():
    from toe_opt.optimizer_requests import Request, gait_options
    base = SolveOptions()
    paper, v0 = gait_options(base, '9link', 'paper', 0.0)
    assert v0 is None and not paper.speed_matched and paper.objective == 'effort'
    fast, v = gait_options(base, '9link', 'ho-after-lhs', 1.2)
    assert v == 1.2 and fast.speed_matched and fast.objective == 'effort-per-distance'
    assert fast.sequence == 'ho-after-lhs'
    keys = {Request('9link', 1.8, 80.0, o, s).key()
            for o, s in ((paper, None), (fast, 1.2), (fast, 1.1),
                         (gait_options(base, '9link', 'ho-after-lts', 1.2)[0], 1.2))}
    assert len(keys) == 4
    for bad in ((base, '9link', 'sideways', 0.0), (base, '7link', 'ho-after-lhs', 0.0),
                (base, '9link', 'paper', 0.05), (base, '9link', 'paper', math.nan),
                (base, '9link', 'paper', -1.0)):
        with pytest.raises(ValueError):
            gait_options(*bad)


def test_speed_ramp_ends_at_the_target_in_small_steps():
    from toe_opt.tuning.speed_ramp import SPEED_STEP_M_S, seed_speed, speed_ramp
    ref = load_reference('9link', 'passive')
    p = Anthropometry.from_subject(1.70, 65.0, '9link')
    v0 = seed_speed(ref, p)
    ramp = speed_ramp(ref, p, 1.2)
    assert ramp[-1] == 1.2 and len(ramp) == math.ceil((1.2 - v0) / SPEED_STEP_M_S - 1e-9)
    steps = np.diff([v0] + ramp)
    assert np.all(steps > 0) and np.all(steps <= SPEED_STEP_M_S + 1e-12)
    assert speed_ramp(ref, p, v0) == [v0]


def test_a_solution_on_the_mesh_acceleration_limit_says_so():
    ref = load_reference('9link', 'passive')
    lim = ref.options['max_joint_accel_rad_s2']
    peak = {n: max(float(np.max(np.abs(a[i]))) for a in ref.traj.ddq)
            for i, n in enumerate(ref.coord_names)}
    expect = [n for n in ref.coord_names[2:] if peak[n] >= lim * (1 - 1e-3)]
    assert expect                                     # the shipped reference leans on it
    got = ref.acceleration_bounds()
    assert got == [f'max acceleration {lim:g} rad/s^2 ({n})' for n in expect]
    assert all(b in ref.active_bounds(Walker(ref.params)) for b in got)
    ref.options = dict(ref.options, max_joint_accel_rad_s2=10 * lim)
    assert ref.acceleration_bounds() == []


def _fake_study(monkeypatch, fails):
    """run_variant with fake solves (paper, ho-after-lhs, ts-after-to at 0.98 and 1.4): a
    solve of ``seq`` from ``seed`` fails when ``fails(seq, seed)``. Returns (the calls as
    (sequence, condition, seed sequence, seed condition, ok), the points)."""
    from types import SimpleNamespace
    from toe_opt.tuning import model_study as ms

    calls = []
    cost = {'paper': 2.0, 'ho-after-lhs': 1.5, 'ts-after-to': 1.8}

    def sol(seq, cond, ok, seed):
        return SimpleNamespace(sequence=seq, stats={'success': ok, 'cost': cost[seq], 'status':
                               'Solve_Succeeded' if ok else 'Maximum_Iterations_Exceeded'},
                               verified=ok, verification=None, cond=cond, seed=seed,
                               options={'toe': 'passive'})

    class FakeSequence:
        def __init__(self, params, variant, sequence, options, log, mesh=None, cache=None):
            self.params, self.variant, self.sequence = params, variant, sequence
            self.spring = self.locked = SimpleNamespace(prepare=lambda _: 0.0)

        def solve(self, cond, speed, seed, same):
            ok = not fails(self.sequence, seed)
            calls.append((self.sequence, cond, seed.sequence, seed.cond, ok))
            return sol(self.sequence, cond, ok, seed)

    refs = {seq: sol(seq, 'reference', True, None) for seq in cost}
    monkeypatch.setattr(ms, '_Sequence', FakeSequence)
    monkeypatch.setattr(ms, 'load_reference', lambda model, toe=None, seq='paper':
                        refs.get(seq))
    monkeypatch.setattr(ms, 'speed_ramp', lambda seed, params, target: [target])
    monkeypatch.setattr(ms, 'toe_locked', lambda options: False)
    monkeypatch.setattr(ms, 'point_dict', lambda cond, s, tried: {
        'condition': cond, 'sequence': s and s.sequence, 'tried': tried})
    monkeypatch.setattr(ms, 'verification_note', lambda v: ('', 'verified'))
    variant = ms.Variant('v', 'a reason', 'effort-per-distance', True, tuple(cost))
    points = ms.run_variant(Anthropometry.from_subject(1.83, 80.0, '9link'), variant,
                            {c: 1.1 for c in ms.CONDITIONS}, SolveOptions(), lambda s: None,
                            conditions=('0.98', '1.4'))
    return [c for c in calls if c[0] == 'ts-after-to'], points


def test_a_sequence_whose_own_start_fails_starts_again_from_an_earlier_optimum(monkeypatch):
    """The orchestration alone (fake solves): ts-after-to's own reference does not reach the
    speed; it starts again from the cheapest optimum an earlier sequence found at that
    condition (ho-after-lhs here, not the first sequence), and every later condition of
    ts-after-to is then warm from its own first result."""
    ts, points = _fake_study(monkeypatch, lambda seq, seed: seq == 'ts-after-to' and
                             seed.sequence == 'ts-after-to' and seed.cond == 'reference')
    assert ts[0] == ('ts-after-to', '0.98', 'ts-after-to', 'reference', False)
    assert ts[1] == ('ts-after-to', '0.98', 'ho-after-lhs', '0.98', True)   # the cheapest
    assert ts[2] == ('ts-after-to', '1.4', 'ts-after-to', '0.98', True)     # its own chain
    assert len(ts) == 3
    assert all(p['tried']['ts-after-to']['verified'] for p in points)
    assert [p['sequence'] for p in points] == ['ho-after-lhs', 'ho-after-lhs']


def test_when_the_cheapest_borrowed_start_fails_too_the_first_optimum_is_tried(monkeypatch):
    ts, points = _fake_study(monkeypatch, lambda seq, seed: seq == 'ts-after-to' and
                             seed.sequence in ('ts-after-to', 'ho-after-lhs') and
                             seed.cond in ('reference', '0.98'))
    assert [c[2:] for c in ts[:3]] == [('ts-after-to', 'reference', False),
                                      ('ho-after-lhs', '0.98', False),
                                      ('paper', '0.98', True)]       # the first sequence's
    assert points[0]['tried']['ts-after-to']['verified']


def test_a_later_condition_that_fails_from_its_neighbour_tries_another_sequences_optimum(
        monkeypatch):
    ts, points = _fake_study(monkeypatch, lambda seq, seed: seq == 'ts-after-to' and
                             seed.sequence == 'ts-after-to' and seed.cond == '0.98')
    assert [c[1:] for c in ts] == [('0.98', 'ts-after-to', 'reference', True),
                                  ('1.4', 'ts-after-to', '0.98', False),
                                  ('1.4', 'ho-after-lhs', '1.4', True)]
    assert points[1]['tried']['ts-after-to']['verified']


def test_joined_events_take_the_mean_time_of_the_source_events():
    from toe_opt.collocation.guesses import domain_ends_from
    paper = [0.30, 0.32, 0.55, 0.57, 0.70]                 # RHO LHS LTS RTJO RTO
    assert domain_ends_from(paper, [1] * 5, [2, 2, 1]) == pytest.approx([0.31, 0.56, 0.70])
    # and back: a joined source event stands for both of its events
    assert domain_ends_from([0.31, 0.56, 0.70], [2, 2, 1], [1] * 5) == pytest.approx(
        [0.31, 0.31, 0.56, 0.56, 0.70])
    # the same events in another order: the k-th takes the k-th earliest time (as before)
    assert domain_ends_from([0.2, 0.5, 0.7], [1, 1, 1], [1, 1, 1]) == [0.2, 0.5, 0.7]


def test_the_coincident_reference_has_no_collapsed_domain_and_beats_the_paper_order():
    """The shipped passive references (paper formulation, k free): joining the events the
    paper-order optimum squeezes onto its 0.02 s minimum removes those domains; README:
    1.6422 against 2.2451, heel-off at the other heel strike, 50 % of the gait cycle."""
    from toe_opt.solutions.gait_metrics import gait_metrics
    from gait_analysis.events.synthetic import synthesize
    ref, paper = load_reference('9link', 'passive', 'coincident'), load_reference('9link', 'passive')
    assert ref.sequence == 'coincident' and ref.verified and ref.stats['success']
    w = Walker(ref.params)
    assert collapsed_domains(ref) == [] and collapsed_domains(paper) == ['RHO_LHS', 'LTS_RTJO']
    assert ref.stats['cost'] < 0.8 * paper.stats['cost']
    m = gait_metrics(ref, w)
    assert m['heel_off_pct_gait_cycle'] == pytest.approx(50.0, abs=1e-9)
    assert 0 < m['heel_off_pct_gait_cycle'] < m['stance_pct_gait_cycle'] < 100
    assert not math.isnan(ref.push_off_stiffness_nm_per_rad())
    from toe_opt.solutions.stance_curves import stance_curves
    assert set(stance_curves(ref)) == {'hip', 'knee', 'ankle', 'toe'}   # from RHO+LHS
    # a synthetic recording of it has both events of each joined pair, at one instant
    rec = synthesize(ref, w, [d.contacts for d in ref.domains], steps=2, marker_rate_hz=100)
    truth = [e for e in rec.truth if e.source_id == 'domain']
    first = {(e.side, e.type): e.time_s for e in reversed(truth)}
    assert first[('right', 'heel_off')] == first[('left', 'heel_strike')]
    assert first[('right', 'toe_joint_off')] == first[('left', 'foot_flat')]


def test_the_locked_toe_is_held_at_rate_and_acceleration_too():
    """Held at the angle alone (every point), the toe could swing between the points: the
    Hermite-Simpson cubic through zero angles with equal non-zero end rates, on the
    acceleration bound, with a free holding torque. Each domain therefore also pins the
    toe's rate and acceleration at its first point (the defects carry zero on from there)."""
    import casadi as ca
    pb = StepProblem(Anthropometry.from_subject(1.83, 80, '9link'),
                     SolveOptions(nodes_per_domain=5, toe='locked', sequence='coincident'))
    ti = pb.opti
    jac = ca.Function('j', [ti.x, ti.p], [ca.jacobian(ti.g, ti.x)])(
        np.zeros(ti.nx), np.ones(ti.np)).sparse().tocsr()
    lbg, ubg = (np.asarray(b, float).ravel() for b in pb._bounds(np.ones(ti.np)))
    single = {}                            # column -> an equality row that holds it alone
    for r in range(jac.shape[0]):
        a, b = jac.indptr[r], jac.indptr[r + 1]
        if b - a == 1 and lbg[r] == ubg[r] == 0:
            single[int(jac.indices[a])] = r

    def column(expr):
        c = ca.Function('c', [ti.x], [ca.jacobian(expr, ti.x)])(np.zeros(ti.nx)).sparse()
        (col,) = c.nonzero()[1]
        return int(col)

    names = pb.walker.coord_names
    for V in pb.vars:
        for side in ('r', 'l'):
            i = names.index(f'{side}_mtp')
            assert column(V['dq'][i, 0]) in single and column(V['ddq'][i, 0]) in single
            assert all(column(V['q'][i, j]) in single for j in range(5))


def test_every_sequence_gets_the_paper_sequences_points_per_step():
    from toe_opt.tuning.study_sequence import nodes_for
    for seq in sequences_for('9link'):
        n = len(domains_for('9link', seq))
        for nodes in (5, 11, 21):
            m = nodes_for('9link', seq, nodes)
            assert m % 2 == 1 and m >= nodes
            # within one interval per domain of the paper's points per step
            assert abs(m * n - nodes * 5) <= 2 * n, (seq, nodes, m)
    assert nodes_for('9link', 'coincident', 11) == 19 and nodes_for('9link', 'paper', 11) == 11


def test_a_spring_condition_starts_from_the_locked_toe():
    """A failed spring condition is retried from its nearest solved condition, which may be
    the locked toe (other contact rows): its forces are mapped by contact point. (Before, the
    warm start set the locked toe's force rows on the spring's, and the study stopped with a
    dimension mismatch.)"""
    from toe_opt.model.toe_models import toe_locked
    from toe_opt.tuning.variants import variant_named
    from toe_opt.tuning.study_sequence import StudySequence
    p = Anthropometry.from_subject(1.83, 80, '9link')
    run = StudySequence(p, variant_named('speed-effort'), 'coincident',
                        SolveOptions(nodes_per_domain=5, max_iter=3), lambda s: None,
                        mesh='per-domain')
    ref = load_reference('9link', 'passive', 'coincident')
    locked = run.solve('inf', 1.1, ref, False)
    assert toe_locked(locked.options)
    sol = run.solve('0.98', 1.1, locked, False)
    assert sol.stats['iterations'] >= 1 and [f.shape[0] for f in sol.traj.f] == \
        [d.n_constraints for d in run.spring.domains]


def test_a_double_support_cap_holds_and_is_reported_as_an_active_bound():
    """max_double_support_s (the probe of scripts/double_support_cost.py): the domains with
    both feet down last no longer than the cap, the optimum says it sits on it, and it costs
    no less than the free one. The capped solve starts from the free optimum, as the probe's
    do: from the reference it may find another basin below the cap (resampled onto this
    mesh along the source's interpolant, a start since kept for finer meshes only, it found
    5.117 with 0.199 s, against the free 5.365 with 0.318 s)."""
    from dataclasses import replace
    p = Anthropometry.from_subject(1.83, 80, '9link')
    base = SolveOptions(nodes_per_domain=5, toe='passive', max_iter=300, speed_matched=True,
                        objective='effort-per-distance')
    ref = load_reference('9link', 'passive')
    out, start = [], (ref.traj, ref.params)
    for cap in (0.0, None):
        if cap is None:                      # 80 % of the free optimum's double support
            cap = 0.8 * out[0][1]
        pb = StepProblem(p, replace(base, max_double_support_s=cap))
        pb.fix_stiffness(0.98 * 180 / math.pi)
        pb.match_speed(1.1)
        pb.warm_start(*start, dual=False)
        traj, stats = pb.solve()
        start = (traj, p)
        assert stats['success'], stats['status']
        sol = StepSolution.from_problem(pb, traj, stats, verify=False)
        ds = sum(T for T, d in zip(traj.durations, pb.domains) if d.double_support)
        out.append((stats['cost'], ds, sol.active_bounds(Walker(p))))
    (free_cost, free_ds, free_bounds), (cost, ds, bounds) = out
    assert sum(d.double_support for d in pb.domains) == 3       # LHS_LTS, LTS_RTJO, RTJO_RTO
    assert free_ds > 0.05 and not any('double support' in b for b in free_bounds)
    assert ds <= 0.8 * free_ds + 1e-6
    assert f'max double support {0.8 * free_ds:g} s' in bounds
    assert cost >= free_cost * (1 - 1e-3)


def test_the_study_cache_key_follows_the_start_and_the_problem(tmp_path):
    """The same seed read back from its file gives the same key (a rerun finds its entries);
    another seed, stiffness, speed, kind of start or option gives another; the wall-clock
    limit does not (a cut solve is never stored)."""
    from dataclasses import replace
    from toe_opt.tuning.study_cache import StudyCache
    p = Anthropometry.from_subject(1.83, 80, '9link')
    opt = SolveOptions(nodes_per_domain=5, toe='passive', speed_matched=True,
                       objective='effort-per-distance')
    pb = StepProblem(p, opt)
    cache = StudyCache(str(tmp_path / 'c'))
    ref = load_reference('9link', 'passive')
    ref.save(str(tmp_path / 'ref.json'), Walker(ref.params))
    back = StepSolution.load(str(tmp_path / 'ref.json'))
    k = 0.98 * 180 / math.pi
    key = cache.key(pb, k, 1.1, ref, 'nearby')
    assert cache.key(pb, k, 1.1, back, 'nearby') == key
    other = load_reference('9link', 'passive', 'coincident')
    assert len({key, cache.key(pb, k, 1.1, other, 'nearby'), cache.key(pb, 2 * k, 1.1, ref, 'nearby'),
                cache.key(pb, k, 1.2, ref, 'nearby'), cache.key(pb, k, 1.1, ref, 'dual')}) == 5
    pb.opt = replace(opt, max_wall_time_s=60.0)
    assert cache.key(pb, k, 1.1, ref, 'nearby') == key
    pb.opt = replace(opt, max_iter=100)
    assert cache.key(pb, k, 1.1, ref, 'nearby') != key
    sol = StepSolution.from_problem(pb, ref.traj, {'success': False, 'status': 'cut',
                                                   'iterations': 1, 'solve_time_s': 1.0,
                                                   'cost': 1.0}, verify=False)
    cache.store(key, sol)                    # not converged: not kept
    assert cache.load(key) == (None, None)


def test_the_speed_ramp_ends_at_the_measured_speed_itself():
    """The last solve of a speed ramp is at the target speed, not at its value rounded for
    the log (1.1188 for the study's 1.11884 m/s)."""
    from types import SimpleNamespace
    from toe_opt.tuning.model_study import _first
    ref = load_reference('9link', 'passive', 'coincident')
    speeds = []

    class Run:
        variant = SimpleNamespace(name='speed-effort', speed_matched=True)
        params, sequence = Anthropometry.from_subject(1.83, 80, '9link'), 'coincident'

        def solve(self, cond, v, seed, same):
            speeds.append(v)
            return SimpleNamespace(stats={'success': True})
    lines = []
    _first(Run(), '0.98', 1.1188416, ref, lines.append)
    assert len(speeds) >= 2 and speeds[-1] == 1.1188416
    assert '1.1188]' in lines[0]


def _refused_in_one_line(name: str, cases) -> None:
    """``scripts/NAME.py --study STUDY ARGS`` exits 2 with one line ``NAME: error: ...MSG``
    for each (ARGS, MSG) of ``cases``."""
    script = os.path.join(REPO, 'scripts', name + '.py')
    for args, msg in cases:
        r = subprocess.run([sys.executable, script, '--study', STUDY, *args],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2, r.stderr
        assert r.stderr.startswith(f'{name}: error: ') and msg in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1


def test_the_double_support_probe_refuses_bad_arguments_in_one_line(tmp_path):
    _refused_in_one_line('double_support_cost', (
        (['--caps', '0.2,1.5'], '--caps: seconds in (0, 1)'),
        (['--variant', 'paper'], '--variant paper: not speed-matched'),
        (['--sequence', 'moonwalk'], "--sequence: unknown 'moonwalk'"),
        (['--seed', str(tmp_path / 'none.json')], 'cannot read solution')))


def test_the_mesh_refinement_probe_refuses_bad_arguments_in_one_line(tmp_path):
    _refused_in_one_line('mesh_refinement_gait', (
        (['--refine', '0'], '--refine: whole multipliers >= 1'),
        (['--accels', '300,-5'], '--accels: positive rad/s^2'),
        (['--max-iter', '0'], '--max-iter: at least 1'),
        (['--variant', 'paper'], '--variant paper: not speed-matched'),
        (['--sequence', 'moonwalk'], "--sequence: unknown 'moonwalk'"),
        (['--seed', str(tmp_path / 'none.json')], 'cannot read solution')))


def test_a_refined_mesh_multiplies_each_domains_intervals():
    sys.path.insert(0, os.path.join(REPO, 'scripts'))
    from mesh_refinement_gait import refined
    assert refined([33, 11, 9], 2) == [65, 21, 17]
    assert refined([33, 11, 9], 1) == [33, 11, 9]
    assert refined((5, 3), 3) == [13, 7]
