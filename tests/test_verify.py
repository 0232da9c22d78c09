"""Independent verification of solved steps (toe_opt.verification.verify and `toe_opt verify`).

The fixture ``tests/fixtures/leaky_reference/9link.*`` is the 9-link reference the earlier
transcription shipped: converged, but with free manifold corrections that put 1.6 m/s of
whole-body velocity into one interval. Verification must reject it; the shipped references
made by the fixed transcription must pass.
"""
import copy
import json
import os
import shutil
import subprocess

import numpy as np
import pytest

from toe_opt.errors import SolutionFileError
from toe_opt.solutions.reference import load_reference
from toe_opt.solutions.solution import StepSolution
from toe_opt.verification.checks import Limits
from toe_opt.verification.verify import verify_solution

HERE = os.path.dirname(os.path.abspath(__file__))
LEAKY = os.path.join(HERE, 'fixtures', 'leaky_reference', '9link.json')
ROOT = os.path.dirname(HERE)


@pytest.fixture(scope='module')
def leaky():
    sol = StepSolution.load(LEAKY)
    return sol, verify_solution(sol)


@pytest.fixture(scope='module', params=['7link', '9link'])
def shipped(request):
    sol = load_reference(request.param)
    return sol, verify_solution(sol, Limits(friction=sol.options.get('friction', 0.8)))


def test_the_earlier_reference_is_rejected_for_its_hidden_impulse(leaky):
    sol, v = leaky
    assert sol.stats['success']                       # IPOPT was happy with it
    assert not v.verified
    mom = v.check('momentum balance')
    assert not mom.passed and mom.value > 1.0         # m/s of whole-body velocity
    assert mom.where.startswith('RTJO_RTO')
    assert not v.check('forward simulation: COM velocity').passed
    assert not v.check('energy residual').passed
    # the ground supplies ~0.89 of the weight over the step: the rest came from nowhere
    assert v.details['vertical_support_fraction'] < 0.95


def test_shipped_references_pass(shipped):
    sol, v = shipped
    assert v.verified, v.report()
    assert v.check('momentum balance').value < 0.005
    assert abs(v.details['vertical_support_fraction'] - 1.0) < 0.01
    assert sol.verified                              # the check stored with the file agrees


def test_an_injected_impulse_is_found_where_it_was_put(shipped):
    """Add 0.05 m/s forward to the base velocity from one knot to the end of the step: the
    interval that ends at that knot gains momentum no force explains."""
    sol, _ = shipped
    bad = copy.deepcopy(sol)
    d = 0
    j = 4                                             # knot 4 = end of interval 1
    for dd in range(d, len(bad.traj.dq)):
        bad.traj.dq[dd][0, (j if dd == d else 0):] += 0.05
    v = verify_solution(bad)
    assert not v.verified
    mom = v.check('momentum balance')
    assert mom.value == pytest.approx(0.05, rel=0.25)
    assert mom.where == f'{sol.domain_names[d]} interval 1'


def test_forward_simulation_catches_a_torque_that_does_not_fit():
    sol = load_reference('7link')
    bad = copy.deepcopy(sol)
    bad.traj.u[0][:, 3] *= 2.0                        # interval 1's midpoint torques doubled
    v = verify_solution(bad)
    fw = v.check('forward simulation: COM velocity')
    assert not fw.passed and fw.where == f'{sol.domain_names[0]} interval 1'


def test_each_coordinate_gap_shows_a_light_segment_error_the_com_does_not():
    """0.2 N m more on the swinging toe at one midpoint: the toe joint's knot-to-knot gap grows
    tenfold and more and fails the joint checks there, the COM velocity gap barely moves."""
    sol = load_reference('9link', 'passive')
    i = sol.coord_names.index('l_mtp')
    before = verify_solution(sol)
    bad = copy.deepcopy(sol)
    bad.traj.u[0][i - 3, 3] += 0.2                    # interval 1's midpoint, first domain
    after = verify_solution(bad)
    g0 = before.details['forward_simulation_coordinate_gaps']
    g1 = after.details['forward_simulation_coordinate_gaps']
    assert list(g0) == list(sol.coord_names)
    assert all(np.isfinite(v['position']) and np.isfinite(v['velocity']) for v in g0.values())
    assert g1['l_mtp']['velocity'] > 10 * g0['l_mtp']['velocity']
    com0 = before.check('forward simulation: COM velocity').value
    com1 = after.check('forward simulation: COM velocity').value
    assert com1 < 2 * com0 + 1e-4
    assert before.verified and not after.verified
    failed = [c.name for c in after.checks if not c.passed]
    assert failed == ['forward simulation: joint angles', 'forward simulation: joint rates']
    d0 = sol.domain_names[0]
    assert all(after.check(n).where == f'l_mtp, {d0} interval 1' for n in failed)


def test_solution_file_describes_itself():
    sol = load_reference('9link')
    with open(os.path.join(ROOT, 'ros_ws', 'src', 'toe_opt', 'toe_opt', 'data', 'reference',
                           '9link.json')) as f:
        doc = json.load(f)
    assert doc['units']['f'].startswith('N') and doc['units']['impulse'].startswith('N s')
    for d, arr in zip(doc['domains'], sol.traj.f):
        assert len(d['contacts']) == arr.shape[0]
        assert all(c['axis'] in ('x', 'z') and c['side'] in ('r', 'l') for c in d['contacts'])
    impacts = [e for e in doc['events'] if e['impact']]
    assert [e['name'] for e in impacts] == ['LHS', 'LTS']
    for e in impacts:
        assert len(e['impulse_rows']) == len(e['impulse_ns'])
        # normal impulses push, never pull
        assert all(v >= -1e-6 for r, v in zip(e['impulse_rows'], e['impulse_ns'])
                   if r['axis'] == 'z')
    assert '<robot' in doc['urdf'] and doc['verification']['verified'] is True


def _run_verify(*args):
    exe = os.path.join(ROOT, 'scripts', 'run')
    return subprocess.run([exe, 'toe_opt', 'verify', *args], capture_output=True, text=True,
                          timeout=120)


def test_verify_cli_exit_status_and_report(tmp_path):
    ref = os.path.join(ROOT, 'ros_ws', 'src', 'toe_opt', 'toe_opt', 'data', 'reference',
                       '7link.json')
    r = _run_verify(ref, '--json', str(tmp_path / 'report.json'))
    assert r.returncode == 0, r.stdout + r.stderr
    assert 'verification: verified' in r.stdout
    with open(tmp_path / 'report.json') as f:
        assert json.load(f)['verified'] is True
    r = _run_verify(LEAKY)
    assert r.returncode == 1 and 'NOT verified' in r.stdout and 'FAIL momentum balance' in r.stdout


def test_verify_cli_damaged_files_one_line_error(tmp_path):
    for name in ('9link.json', '9link.npz'):
        shutil.copy(os.path.join(os.path.dirname(LEAKY), name), tmp_path / name)
    npz = tmp_path / '9link.npz'
    npz.write_bytes(npz.read_bytes()[: npz.stat().st_size // 2])
    r = _run_verify(str(tmp_path / '9link.json'))
    assert r.returncode == 2
    assert r.stderr.strip().count('\n') == 0 and 'Traceback' not in r.stderr
    assert 'verify: error:' in r.stderr
    r = _run_verify(str(tmp_path / 'missing.json'))
    assert r.returncode == 2 and 'Traceback' not in r.stderr
    with pytest.raises(SolutionFileError):
        StepSolution.load(str(tmp_path / '9link.json'))


def test_non_finite_arrays_are_refused():
    from toe_opt.errors import VerificationError
    bad = copy.deepcopy(load_reference('7link'))
    bad.traj.q[1][2, 3] = np.nan
    with pytest.raises(VerificationError):
        verify_solution(bad)


def test_open_loop_simulation_chains_the_intervals_like_one_integration():
    """The open-loop domain simulation restarts the integrator at every knot (the torques'
    slope jumps there); it must end where one integration across the whole domain ends."""
    from scipy.integrate import solve_ivp
    from toe_opt.collocation.hermite_simpson import quadratic
    from toe_opt.model.walker import Walker
    from toe_opt.verification.constrained_dynamics import (com_gap, domain_dynamics,
                                                           forward_simulation)
    sol = load_reference('7link')
    w = Walker(sol.params)
    n = w.nq
    com = lambda q: np.array(w.com(q)).ravel()                          # noqa: E731
    vcom = lambda q, dq: np.array(w.com_jacobian(q)).reshape(2, -1) @ dq  # noqa: E731
    d = int(np.argmin(sol.traj.durations))            # the shortest domain: a cheap check
    dd = domain_dynamics(w, sol.domains[d])
    q, dq, u = (np.asarray(getattr(sol.traj, k)[d], float) for k in ('q', 'dq', 'u'))
    K = (q.shape[1] - 1) // 2
    h = float(sol.traj.durations[d]) / K

    def rhs(t, y):
        i = min(int(t / h), K - 1)
        ui = quadratic(u[:, 2 * i], u[:, 2 * i + 1], u[:, 2 * i + 2], t / h - i)
        return np.concatenate([y[n:], dd.accel(y[:n], y[n:], ui)[0]])

    one = solve_ivp(rhs, (0.0, K * h), np.concatenate([q[:, 0], dq[:, 0]]), method='DOP853',
                    rtol=1e-11, atol=1e-11).y[:, -1]
    ep_one = float(np.linalg.norm(com(one[:n]) - com(q[:, -1])))
    ev_one = float(np.linalg.norm(vcom(one[:n], one[n:]) - vcom(q[:, -1], dq[:, -1])))
    ends, open_end = forward_simulation(dd, u, h, K, q, dq)
    ep, ev = com_gap(w, com, vcom, open_end, q, dq, 2 * K)
    assert ep == pytest.approx(ep_one, rel=1e-3, abs=1e-9)
    assert ev == pytest.approx(ev_one, rel=1e-3, abs=1e-8)
    # and it is a real open-loop run: not the last knot-to-knot shot alone
    assert (ep, ev) != com_gap(w, com, vcom, ends[-1], q, dq, 2 * K)


def test_buffered_dynamics_equal_the_casadi_call_in_every_thread():
    """DomainDynamics evaluates through per-thread numpy buffers: each thread gets the plain
    CasADi call's numbers for its own state, and a returned row is not overwritten by the
    next evaluation."""
    from concurrent.futures import ThreadPoolExecutor
    from toe_opt.model.walker import Walker
    from toe_opt.verification.constrained_dynamics import domain_dynamics
    sol = load_reference('7link')
    w = Walker(sol.params)
    dd = domain_dynamics(w, sol.domains[0])
    rng = np.random.default_rng(3)
    states = [(rng.uniform(-1, 1, w.nq), rng.uniform(-2, 2, w.nq)) for _ in range(40)]
    want = [dd.f(q, dq).full().ravel() for q, dq in states]
    first = dd.rows(*states[0])
    M0 = first[0].copy()
    dd.rows(*states[1])
    assert np.array_equal(first[0], M0)
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda s: np.concatenate([np.ravel(a, order='F')
                                                      for a in dd.rows(*s)]), states * 5))
    for g, ref in zip(got, want * 5):
        assert np.array_equal(g, ref)


def test_the_gap_survey_finds_every_shipped_solution_well_inside_the_joint_limits(tmp_path):
    """scripts/coordinate_gap_survey.py over the shipped references and fixtures: every
    reference verified with its worst joint gap under a third of the limits (the README's
    "gross-error limit"), and the leaky fixture failing the joint checks too."""
    import importlib.util
    import math
    spec = importlib.util.spec_from_file_location(
        'coordinate_gap_survey', os.path.join(ROOT, 'scripts', 'coordinate_gap_survey.py'))
    survey = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(survey)
    out = tmp_path / 'gaps.json'
    assert survey.main(['--json', str(out)]) == 0
    rows = {r['solution']: r for r in json.loads(out.read_text())['rows']}
    refs = [r for name, r in rows.items() if '/data/reference/' in name]
    assert len(refs) == 6
    lim = Limits()
    for r in refs:
        assert r['verified'], r
        assert r['angle_gap_rad'] < lim.shot_angle_rad / 3, r
        assert r['rate_gap_rad_s'] < lim.shot_rate_rad_s / 3, r
    leaky = rows[os.path.join('tests', 'fixtures', 'leaky_reference', '9link.json')]
    assert {'forward simulation: joint angles', 'forward simulation: joint rates'} <= \
        set(leaky['failed'])
    assert math.degrees(leaky['angle_gap_rad']) > 45
