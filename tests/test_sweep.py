"""Sensitivity sweep on Dask: continuation chains, failures reported, coefficients, CLI."""
import json
import os
import subprocess
from dataclasses import asdict

import numpy as np
import pytest
from dask.distributed import Client, LocalCluster

from ros_helpers import REPO_ROOT
from toe_opt.tuning.sweep import PointResult, parse_range, run_sweep, sensitivity, to_json
from toe_opt.collocation.transcription import SolveOptions


@pytest.fixture(scope='module')
def client():
    # in-process workers: the test process's cached solvers are reused
    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                           dashboard_address=None)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_parse_range():
    assert parse_range('1.62:1.83:0.07') == [1.62, 1.69, 1.76, 1.83]
    assert parse_range('75:85:4') == [75, 79, 83, 85]
    assert parse_range('75,80') == [75.0, 80.0]
    with pytest.raises(ValueError):
        parse_range('2:1:0.1')


def test_sweep_converges_with_warm_start_chains(client):
    opts = asdict(SolveOptions(nodes_per_domain=11, max_iter=1000))
    res = run_sweep('9link', [1.62, 1.72, 1.83], [75.0, 85.0], opts, client)
    assert len(res) == 5 and all(r.converged for r in res), [(r.height_m, r.status) for r in res]
    assert all(r.verified for r in res), [(r.height_m, r.mass_kg, r.verification) for r in res]
    by = {(r.height_m, r.mass_kg): r for r in res}
    assert by[(1.83, 80.0)].role == 'nominal' and by[(1.83, 80.0)].warm_from is None
    # continuation: each point starts from its neighbour towards the nominal subject
    assert by[(1.72, 80.0)].warm_from == (1.83, 80.0)
    assert by[(1.62, 80.0)].warm_from == (1.72, 80.0)
    assert by[(1.83, 75.0)].warm_from == (1.83, 80.0)
    assert max(r.iterations for r in res if r.role != 'nominal') < 60
    doc = to_json(res, '9link', opts, 1.0, 1)
    s = doc['sensitivity']
    assert set(s['height']) >= {'cost', 'step_length_m', 'speed_m_s'}
    # effort per body weight grows with mass (torques scale with it, the cost divides by it
    # once); its sign against height depends on whether the optimum sits on the travel bound
    assert s['mass']['cost'] > 0 and np.isfinite(s['height']['cost'])
    json.dumps(doc)


def test_subjects_start_from_the_nearest_sweep_point(client):
    opts = asdict(SolveOptions(nodes_per_domain=11, max_iter=1000))
    # (1.72 m, not the paper's 1.62 m: the 1.83 -> 1.62 m chain step alone took 30 s)
    res = run_sweep('9link', [1.72], [], opts, client, [('S1', 1.67, 58.0)])
    s1 = next(r for r in res if r.role == 'subject')
    assert s1.converged and s1.verified and s1.label == 'S1' and s1.warm_from == (1.72, 80.0)
    assert s1.push_off_nm_per_deg is not None


def test_failed_points_are_reported_not_dropped(client):
    opts = asdict(SolveOptions(nodes_per_domain=3, max_iter=2))
    res = run_sweep('7link', [1.70], [78.0], opts, client)
    assert len(res) == 3
    assert all(not r.converged and r.status == 'Maximum_Iterations_Exceeded' for r in res)
    # nothing converged along the chain: each point still started from the built-in guess
    assert all(r.warm_from is None for r in res)
    assert sensitivity(res, 'height') == {}


def test_sensitivity_coefficient_definition():
    def pr(h, m, cost, role):
        return PointResult(h, m, True, 'Solve_Succeeded', 1, 0.1, cost, 0.6, 0.9, 0.7, 1.0,
                           None, role, verified=True)
    res = [pr(1.83, 80, 1.0, 'nominal'), pr(1.647, 80, 0.95, 'height')]   # -10 % -> -5 %
    assert sensitivity(res, 'height')['cost'] == pytest.approx(0.5)
    assert sensitivity(res, 'height')['push_off_nm_per_deg'] == pytest.approx(0.0)


@pytest.mark.slow
def test_sweep_cli_on_a_local_cluster(tmp_path):
    # the CLI's plumbing on a coarse mesh (5 points per domain: the solves converge, the
    # physics checks refuse them at this mesh, so the exit status is 1; 11 points took 136 s)
    out = str(tmp_path / 'sweep.json')
    r = subprocess.run([os.path.join(REPO_ROOT, 'scripts', 'run'), 'toe_opt', 'sweep',
                        '--model', '7link', '--nodes-per-domain', '5', '--heights', '1.75,1.83',
                        '--masses', '82', '--workers', '2', '--json', out, '--subjects',
                        os.path.join(REPO_ROOT, 'tests', 'fixtures', 'toe_experiment',
                                     '01. Preference.xlsx'),
                        '--plots', str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert r.returncode in (0, 1), r.stderr[-2000:]
    doc = json.load(open(out))
    assert doc['workers'] == 2 and doc['n_points'] == 3 + 20
    assert doc['n_verified'] == sum(p['converged'] and p['verified'] for p in doc['points'])
    assert r.returncode == (0 if doc['n_verified'] == doc['n_points'] else 1)
    assert 'verified' in r.stdout
    assert {p['role'] for p in doc['points']} == {'nominal', 'height', 'mass', 'subject'}
    assert len(doc['subjects']) == 20
    s1 = doc['subjects']['S1']
    assert s1['height_m'] == pytest.approx(1.67) and len(s1['preference']) == 5
    assert 'recommended_spring' in s1          # None here: the 7-link model has no toe
    assert 'paper (height)' in r.stdout
    assert os.path.exists(tmp_path / 'sweep_height.png')
