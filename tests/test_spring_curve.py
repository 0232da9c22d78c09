"""The spring curve J(k) (toe_opt.tuning.spring_curve): starts, verification, k*, the JSON fields
the issue names, and the CLI's one-line errors."""
import math
import os
import subprocess

import pytest

from toe_opt.model.anthropometry import Anthropometry
from toe_opt.tuning.spring_curve import compute_curve, curve_json, nearest_tested
from toe_opt.model.stiffness import DEG

pytestmark = pytest.mark.slow
RUN = os.path.join(os.path.dirname(__file__), '..', 'scripts', 'run')
FIELDS = {'k_nm_per_deg', 'cost', 'converged', 'verified', 'starts', 'agreeing_starts',
          'heel_off_pct_gait_cycle', 'stance_pct_gait_cycle', 'stance_time_s', 'step_length_m',
          'speed_m_s', 'peak_toe_angle_deg', 'peak_toe_torque_nm', 'toe_work_j'}


@pytest.fixture(scope='module')
def doc():
    lines = []
    curve = compute_curve(Anthropometry.from_subject(1.83, 80.0, '9link'), [0.56, 0.98, math.inf],
                          starts=2, log=lines.append, include_tested=False)
    return curve_json(curve), lines, curve


def test_points_carry_every_field_and_are_verified(doc):
    d, lines, _ = doc
    assert [p['k_nm_per_deg'] for p in d['points']] == [0.56, 0.98, 'inf']
    for p in d['points']:
        assert FIELDS <= set(p), FIELDS - set(p)
        assert p['converged'] and p['verified'] and p['starts'] >= 1
        assert 1 <= p['agreeing_starts'] <= p['starts']
        assert 0 < p['heel_off_pct_gait_cycle'] < p['stance_pct_gait_cycle'] < 100
        assert p['speed_m_s'] == pytest.approx(p['step_length_m'] /
                                               (p['stance_time_s'] / (p['stance_pct_gait_cycle']
                                                                      / 100) / 2), rel=1e-6)
    finite = [p for p in d['points'] if p['k_nm_per_deg'] != 'inf']
    assert finite[0]['cost'] < finite[1]['cost']          # J rises with k here (README)
    assert finite[0]['peak_toe_angle_deg'] > 10 and d['points'][-1]['peak_toe_angle_deg'] is None
    assert sum(' it ' in ln for ln in lines) >= 5          # one line per solve


def test_free_optimum_is_checked_against_the_curve(doc):
    d, _, _ = doc
    o = d['optimum']
    assert o['verified'] and o['k_nm_per_deg'] >= 0
    lowest = min(p['cost'] for p in d['points'] if p['k_nm_per_deg'] != 'inf')
    # the free spring never costs more than a fixed one it was started from
    assert o['cost'] <= lowest + 1e-3
    # k* lies below the grid here (the softest spring wins), so it is not "next to" 0.56..0.98
    # unless it lies in that range; the verdict and the note must say the same thing
    inside = 0.56 - 1e-9 <= o['k_nm_per_deg'] <= 0.98 + 1e-9
    assert o['agrees_with_curve'] == inside
    assert ('not next to' in o['note']) == (not inside)
    assert d['spring_argmin']['k_nm_per_deg'] == 0.56
    assert d['curve_argmin']['k_nm_per_deg'] in (0.56, 'inf')


def test_a_solver_pool_solves_the_same_pieces(doc):
    """workers=2 (the CLI's default on two cores) runs the pieces in pool processes; each is
    the same solve as in one process: 0.98 from the reference is the fixture's
    continuation-down start (its chain begins there), to 1e-7."""
    d, _, _ = doc
    curve = compute_curve(Anthropometry.from_subject(1.83, 80.0, '9link'), [0.98], starts=1,
                          log=lambda s: None, include_tested=False, workers=2)
    pooled = curve_json(curve)
    (p,) = pooled['points']
    one = d['points'][1]['start_costs']['continuation-down']
    assert p['verified'] and one['verified']
    assert p['start_costs']['continuation-up']['cost'] == pytest.approx(one['cost'], rel=1e-7)
    # the free-k solve ran in the pool too, from that point
    assert pooled['optimum']['verified'] and pooled['optimum']['cost'] <= p['cost'] + 1e-3


def test_subjects_are_dealt_into_chains_from_the_body_nearest_the_reference():
    from toe_opt.tuning.subject_chain import chains, pivot_of
    who = [(1, 1.60, 50.0), (2, 1.80, 81.0), (3, 1.75, 60.0), (4, 1.55, 45.0), (5, 1.70, 70.0),
           (6, 1.75, 56.0)]
    assert pivot_of(who) == (2, 1.80, 81.0)
    # outwards from 1.80 m: 1.75 (60 kg nearer 81 first), 1.75, 1.70, 1.60, 1.55
    assert chains(who, who[1], 2) == [[(3, 1.75, 60.0), (5, 1.70, 70.0), (4, 1.55, 45.0)],
                                      [(6, 1.75, 56.0), (1, 1.60, 50.0)]]
    assert chains(who, who[1], 1) == [[who[2], who[5], who[4], who[0], who[3]]]
    assert chains([who[1]], who[1], 2) == []


def test_a_chain_keeps_the_latest_verified_seed_and_spots_a_new_basin():
    """Seeds: a point that did not verify leaves the earlier body's solution in place;
    _new_basin: a continuation more than AGREE_TOL below the neighbour start."""
    from types import SimpleNamespace as NS
    from toe_opt.tuning.curve_result import CurvePoint, Optimum, SpringCurve, Start
    from toe_opt.tuning.subject_chain import Seeds, _new_basin

    def point(k, *starts):
        p = CurvePoint(k)
        for kind, cost, ok in starts:
            p.consider(Start(kind, cost, True, ok, 10, 1.0), NS(stats={'cost': cost}, tag=kind))
        return p
    first = SpringCurve(None, [point(0.0, ('neighbour', 4.0, True)),
                               point(32.1, ('neighbour', 1.7, True))],
                        Optimum(1.6, 1.4, True, True, '', NS(tag='k*1')))
    second = SpringCurve(None, [point(0.0, ('neighbour', 3.0, False)),
                                point(32.1, ('neighbour', 1.7, True),
                                      ('continuation-up', 1.3, True))],
                         Optimum(1.5, 1.2, False, False, '', NS(tag='k*2')))
    seeds = Seeds()
    seeds.update(first)
    seeds.update(second)
    assert seeds.by_k[0.0].stats['cost'] == 4.0             # the unverified 3.0 is not a seed
    assert seeds.by_k[32.1].tag == 'continuation-up' and seeds.optimum.tag == 'k*1'
    assert _new_basin(second.points[1]) and not _new_basin(first.points[1])
    assert _new_basin(point(1.0, ('neighbour', 2.0, False), ('continuation-up', 2.5, True)))
    assert not _new_basin(point(1.0, ('neighbour', 2.0, True), ('continuation-up', 1.9995,
                                                                True)))


def test_a_chain_without_a_verified_solution_at_a_stiffness_starts_from_a_converged_one():
    """Seeds.start: the chain's verified solution at k first; where it has none (the free
    hinge since the joint checks), its lowest-cost converged one; where nothing converged,
    None (the shipped reference then). A converged, unverified solve is never a result."""
    from types import SimpleNamespace as NS
    from toe_opt.tuning.curve_result import CurvePoint, SpringCurve, Start
    from toe_opt.tuning.subject_chain import Seeds

    def point(k, *starts):
        p = CurvePoint(k)
        for kind, cost, conv, ok in starts:
            p.consider(Start(kind, cost, conv, ok, 10, 1.0), NS(stats={'cost': cost}, tag=kind))
        return p
    free = point(0.0, ('reference', 3.8, True, False), ('continuation-up', 3.1, True, False),
                 ('continuation-down', 2.0, False, False))
    assert free.best is None and math.isnan(free.cost)            # no result
    assert free.best_converged.tag == 'continuation-up'           # 2.0 did not converge
    spring = point(32.1, ('neighbour', 1.7, True, False), ('continuation-up', 1.9, True, True))
    assert spring.best.tag == 'continuation-up'
    lost = point(56.1, ('neighbour', 2.5, False, False))
    seeds = Seeds()
    seeds.update(SpringCurve(None, [free, spring, lost], None))
    assert seeds.start(0.0).tag == 'continuation-up'
    assert seeds.start(32.1).tag == 'continuation-up' and seeds.start(32.1).stats['cost'] == 1.9
    assert seeds.start(56.1) is None and seeds.start(80.2) is None
    # a later body's verified solution at k replaces the converged one
    seeds.update(SpringCurve(None, [point(0.0, ('neighbour', 2.9, True, True))], None))
    assert seeds.start(0.0).stats['cost'] == 2.9


def test_a_runner_last_used_for_another_body_solves_the_curves_own_body():
    """compute_curve with a runner built for another body (the per-subject run's one process
    goes from the reference body to the pivot) sets it to ``params`` before its first solve:
    the 1-process run once solved the pivot as the 1.83 m body."""
    from types import SimpleNamespace as NS

    class Stop(Exception):
        pass

    class Stand:                                # a Runner, without IPOPT
        params = Anthropometry.from_subject(1.83, 80.0, '9link')
        ref, log = NS(toe_model='passive'), None
        solved_as = []

        def set_subject(self, params):
            self.params = params

        def solve(self, k, kind, seed):
            self.solved_as.append((self.params.height_m, self.params.mass_kg))
            raise Stop
    run = Stand()
    with pytest.raises(Stop):
        compute_curve(Anthropometry.from_subject(1.60, 55.0, '9link'), [0.98], starts=1,
                      include_tested=False, runner=run, log=lambda s: None)
    assert run.solved_as == [(1.60, 55.0)]


def test_seeded_solves_start_each_stiffness_from_its_own_seed():
    """solve_task's ('seeded', kind, [(k, seed)]): the pivot's extra start at each stiffness
    from the reference body's solution there (compute_curve's ``seeds``)."""
    from types import SimpleNamespace as NS
    from toe_opt.tuning.curve_result import Start
    from toe_opt.tuning.curve_solves import solve_task
    seen = []

    class Stand:                                # a Runner's solve, without IPOPT
        def solve(self, k, kind, seed):
            seen.append((k, kind, seed.tag))
            return Start(kind, 1.0, True, True, 5, 0.1), NS(tag=f'k{k:g}')
    out = solve_task(Stand(), ('seeded', 'neighbour', [(32.1, NS(tag='a')),
                                                      (56.1, NS(tag='b'))]), None)
    assert seen == [(32.1, 'neighbour', 'a'), (56.1, 'neighbour', 'b')]
    assert [k for k, _, _ in out] == [32.1, 56.1]


def test_a_continuation_chain_goes_on_from_a_converged_unverified_solve():
    """solve_task's chain: each solve starts from the last *converged* one, verified or not
    (the free hinge converges but fails the joint check; the chain must not fall back to its
    first seed), and a solve that did not converge leaves the seed where it was."""
    from types import SimpleNamespace as NS
    from toe_opt.tuning.curve_result import Start
    from toe_opt.tuning.curve_solves import solve_task
    outcome = {0.0: (True, False), 1.0: (False, False), 2.0: (True, True), 3.0: (True, True)}
    seeds_seen = []

    class Stand:                                # a Runner's solve, without IPOPT
        def solve(self, k, kind, seed):
            seeds_seen.append(seed.tag)
            conv, ver = outcome[k]
            return Start(kind, 1.0, conv, ver, 5, 0.1), NS(tag=f'k{k:g}')
    out = solve_task(Stand(), ('chain', 'continuation-up', [0.0, 1.0, 2.0, 3.0]),
                     NS(tag='reference'))
    assert seeds_seen == ['reference', 'k0', 'k0', 'k2']
    assert [k for k, _, _ in out] == [0.0, 1.0, 2.0, 3.0]


def test_a_neighbour_curve_starts_every_point_from_the_other_body(doc):
    """Each stiffness of a new body starts from the other body's solution at that stiffness
    (and continues along its own springs), and reaches the optimum a start from the shipped
    reference reaches."""
    from toe_opt.collocation.transcription import SolveOptions
    from toe_opt.tuning.curve_solves import Runner
    from toe_opt.tuning.subject_chain import Seeds, neighbour_curve
    lines = []
    p1 = Anthropometry.from_subject(1.76, 72.0, '9link')
    run = Runner(p1, SolveOptions(toe='passive', max_iter=500), lines.append)
    seeds = Seeds()
    seeds.update(doc[2])
    assert len(seeds.by_k) == 3 and seeds.optimum is not None
    d = curve_json(neighbour_curve(run, p1, [p.k_nm_per_rad for p in doc[2].points], seeds))
    assert (d['height_m'], d['mass_kg']) == (1.76, 72.0)
    for p in d['points']:
        assert p['verified'] and list(p['start_costs'])[0] == 'neighbour', p
        assert p['start_costs']['neighbour']['verified'], p
    # 0.56 and 0.98 also continue from each other; the locked toe has no continuation
    assert set(d['points'][0]['start_costs']) == {'neighbour', 'continuation-down'}
    assert set(d['points'][1]['start_costs']) == {'neighbour', 'continuation-up'}
    assert list(d['points'][2]['start_costs']) == ['neighbour']
    st, _ = run.solve(0.98 / DEG, 'reference', run.ref)
    assert st.verified
    at = d['points'][1]
    assert at['start_costs']['neighbour']['cost'] == pytest.approx(st.cost, rel=1e-4)
    assert at['cost'] <= st.cost * (1 + 1e-4)
    o = d['optimum']
    assert o['verified'] and o['cost'] <= d['points'][0]['cost'] + 1e-3
    assert sum('free from neighbour' in ln for ln in lines) == 1
    assert sum(' reference ' in ln for ln in lines) == 1      # only the check above


def test_nearest_tested_spring():
    assert nearest_tested(0.093 / DEG) == 0.0
    assert nearest_tested(0.8 / DEG) == 0.98
    assert math.isinf(nearest_tested(math.inf))


def test_cli_bad_arguments_are_one_line(tmp_path):
    for args in (['--stiffness', '0.5,-1'], ['--starts', '9'],
                 ['--min-domain-time', 'NOPE=0.1'], ['--study', str(tmp_path)]):
        r = subprocess.run([RUN, 'toe_opt', 'spring_curve', '--stiffness', '0.98', *args],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and 'Traceback' not in r.stderr, (args, r.stderr)
    # the module run as a script (python -m) reaches the --subjects path too
    import sys
    r = subprocess.run([sys.executable, '-m', 'toe_opt.spring_curve_cli', '--subjects',
                        str(tmp_path / 'missing.xlsx'), '--stiffness', '2'],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and 'Traceback' not in r.stderr, r.stderr
    assert 'missing.xlsx' in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_subjects_end_to_end_on_three_bodies(tmp_path):
    """``spring_curve --subjects --subject-ids``: the pivot and one body per chain, coarse
    mesh (plumbing: at 5 points per domain few points verify), one start, two solver
    processes; every body gets the five tested springs and k*, its
    lowest-effort recommendation is its cheapest verified tested point, and the hit rate
    counts exactly the recommended bodies."""
    import json
    pref = os.path.join(os.path.dirname(__file__), 'fixtures', 'toe_experiment',
                        '01. Preference.xlsx')
    out = tmp_path / 'subjects.json'
    r = subprocess.run([RUN, 'toe_opt', 'spring_curve', '--subjects', pref, '--subject-ids',
                        '12,8,18', '--nodes-per-domain', '5', '--starts', '1',
                        '--workers', '2', '--json', str(out), '--plot', str(tmp_path)],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode in (0, 1), r.stderr[-2000:]
    doc = json.loads(out.read_text())
    assert doc['subject_starts'] == 'neighbour'
    assert sorted(row['subject'] for row in doc['subjects']) == [8, 12, 18]
    for row in doc['subjects']:
        ks = [p['k_nm_per_deg'] for p in row['points']]
        assert ks == [0.0, 0.56, 0.98, 1.4, 'inf'], ks
        assert row['wall_time_s'] > 0 and 'k_nm_per_deg' in row['optimum']
        ok = [p for p in row['points'] if p['verified']]
        if ok:
            best = min(ok, key=lambda p: p['cost'])
            label = 'inf' if best['k_nm_per_deg'] == 'inf' else f'{best["k_nm_per_deg"]:g}'
            assert row['recommended']['lowest_effort'] == label
        assert f'subject {row["subject"]}:' in r.stdout
    assert (tmp_path / 'spring_curve_subjects.png').stat().st_size > 10_000
    recommended = sum(bool(row['recommended']['lowest_effort']) for row in doc['subjects'])
    assert doc['agreement']['lowest_effort']['n'] == recommended
    # the pivot (nearest 1.83 m / 80 kg) ran the full curve; the others were chained
    assert 'S8' in r.stdout and 'S12' in r.stdout and 'S18' in r.stdout
    # the shipped reference's own body ran first (its verified points, none on this coarse
    # mesh, would be the pivot's extra starts)
    assert 'reference body (1.83 m / 80.0 kg): full 1-start curve' in r.stdout
    assert r.stdout.index('reference body: done') < r.stdout.index('S8 (pivot')
    # a subject the survey does not have is one line, exit 2
    r = subprocess.run([RUN, 'toe_opt', 'spring_curve', '--subjects', pref, '--subject-ids',
                        '8,99'], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and 'no subject 99' in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
