"""Compiled C derivatives: built in the background, identical to the interpreted ones, checked
on every load (a damaged one deleted and compiled again), swapped in at the next solve, never
retried after a failed compile."""
import os
import signal
import time

import pytest

from toe_opt.collocation import compiled_derivatives as cd
from toe_opt.collocation import ipopt_solver
from toe_opt.collocation.transcription import SolveOptions, StepProblem
from toe_opt.model.anthropometry import Anthropometry

PARAMS = Anthropometry.from_subject(1.83, 80.0, '7link')
OPTS = dict(nodes_per_domain=3, max_iter=300)


@pytest.fixture
def fresh(tmp_path, monkeypatch):
    """An empty cache folder and an empty in-process table (a new process), compiling on."""
    monkeypatch.setenv('TOETUNE_SOLVER_CACHE', str(tmp_path))
    monkeypatch.setenv('TOETUNE_COMPILE', 'on')
    monkeypatch.setattr(ipopt_solver, '_SOLVERS', {})
    monkeypatch.setattr(ipopt_solver, '_CODE', {})
    if cd.compiler() is None:
        pytest.skip('no C compiler on this machine')
    return tmp_path


def _wait_for_library(pb, timeout_s=240.0) -> str:
    st = ipopt_solver._CODE[ipopt_solver.structure_key(pb)]
    lib = cd.library_dir(st['dir'], st['entry'], cd.compiler())
    t0 = time.monotonic()
    while not os.path.isdir(lib):
        assert time.monotonic() - t0 < timeout_s, open(lib + '.log').read()
        assert not os.path.exists(lib + '.failed'), open(lib + '.failed').read()
        time.sleep(0.3)
    return lib


def _solve(pb):
    pb.interpolation_guess()
    _, stats = pb.solve()
    return stats


def test_compiled_solve_is_the_interpreted_one_and_arrives_mid_process(fresh, monkeypatch):
    monkeypatch.setattr(ipopt_solver, 'LOOK_EVERY_S', 1e9)     # not looked for yet
    pb = StepProblem(PARAMS, SolveOptions(**OPTS))
    pb.prepare(False)
    assert pb.derivatives_code == 'compiling'
    assert ipopt_solver.derivatives_note(pb) == 'built, interpreted, C compiling in the background'
    interpreted = _solve(pb)
    key = ('derivatives', ipopt_solver.structure_key(pb))
    assert ipopt_solver._SOLVERS[key]['hess_lag'].class_name() != 'External'
    lib = _wait_for_library(pb)
    assert sorted(os.listdir(lib)) == ['grad_f.so', 'hess_lag.so', 'jac_g.so', 'manifest.json']
    # this process: its next solve finds the libraries and rebuilds its solver on them
    monkeypatch.setattr(ipopt_solver, 'LOOK_EVERY_S', 0.0)
    compiled = _solve(pb)
    assert pb.derivatives_code == 'compiled'
    assert ipopt_solver._SOLVERS[key]['hess_lag'].class_name() == 'External'
    assert ipopt_solver._SOLVERS[key]['nlp'].class_name() != 'External'
    assert compiled['iterations'] == interpreted['iterations'] > 5
    assert compiled['cost'] == pytest.approx(interpreted['cost'], rel=1e-12)
    # a new process loads them at set-up
    monkeypatch.setattr(ipopt_solver, '_SOLVERS', {})
    monkeypatch.setattr(ipopt_solver, '_CODE', {})
    pb2 = StepProblem(PARAMS, SolveOptions(**OPTS))
    pb2.prepare(False)
    assert (pb2.derivatives_from, pb2.derivatives_code) == ('disk cache', 'compiled')
    assert _solve(pb2)['cost'] == compiled['cost']
    # a damaged library is deleted at the next load and compiled again
    path = os.path.join(lib, 'jac_g.so')
    with open(path, 'r+b') as f:
        f.seek(os.path.getsize(path) // 2)
        f.write(b'\x00garbage\x00')
    monkeypatch.setattr(ipopt_solver, '_SOLVERS', {})
    monkeypatch.setattr(ipopt_solver, '_CODE', {})
    pb3 = StepProblem(PARAMS, SolveOptions(**OPTS))
    pb3.prepare(False)
    assert pb3.derivatives_code == 'compiling' and not os.path.exists(lib)
    with open(lib + '.lock') as f:
        os.kill(int(f.read()), signal.SIGTERM)          # not waited for


def test_a_failed_compile_is_noted_and_not_retried(fresh, monkeypatch):
    monkeypatch.setattr(ipopt_solver, 'LOOK_EVERY_S', 0.0)
    monkeypatch.setenv('CC', 'false')            # a "compiler" that always fails
    pb = StepProblem(PARAMS, SolveOptions(**OPTS))
    pb.prepare(False)
    st = ipopt_solver._CODE[ipopt_solver.structure_key(pb)]
    lib = cd.library_dir(st['dir'], st['entry'], cd.compiler())
    t0 = time.monotonic()
    while not os.path.exists(lib + '.failed'):
        assert time.monotonic() - t0 < 60
        time.sleep(0.2)
    assert 'false failed on grad_f.c' in open(lib + '.failed').read()
    while os.path.exists(lib + '.lock'):
        time.sleep(0.1)
    assert cd.start_build(st['dir'], st['entry']) == 'failed'
    stats = _solve(pb)                           # still solves, interpreted
    assert stats['success'] and pb.derivatives_code == 'failed'
    assert 'the C compile failed' in ipopt_solver.derivatives_note(pb)


def test_off_starts_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv('TOETUNE_SOLVER_CACHE', str(tmp_path))
    monkeypatch.setenv('TOETUNE_COMPILE', 'off')
    monkeypatch.setattr(ipopt_solver, '_SOLVERS', {})
    monkeypatch.setattr(ipopt_solver, '_CODE', {})
    pb = StepProblem(PARAMS, SolveOptions(**OPTS))
    pb.prepare(False)
    assert pb.derivatives_code == 'off'
    assert [f for f in os.listdir(tmp_path) if not f.endswith('.casadi')] == []


def test_a_compiler_that_finishes_second_keeps_the_first_library(fresh, monkeypatch):
    """Two compiler processes (a lock taken over from a stalled one): the later one's rename
    finds the folder in place, discards its own copy and does not note a failure. (A stand-in
    compiler that only writes its output: no library here is ever loaded.)"""
    from toe_opt.collocation import derivative_compiler
    fake = fresh / 'fakecc.sh'
    fake.write_text('out=""\nwhile [ $# -gt 0 ]; do [ "$1" = "-o" ] && out="$2"; shift; done\n'
                    '[ -n "$out" ] && echo fake > "$out"\nexit 0\n')
    monkeypatch.setenv('CC', f'sh {fake}')
    monkeypatch.setenv('TOETUNE_COMPILE', 'off')          # the entry only, no compile yet
    pb = StepProblem(PARAMS, SolveOptions(**OPTS))
    pb.prepare(False)
    monkeypatch.setenv('TOETUNE_COMPILE', 'on')
    st = ipopt_solver._CODE[ipopt_solver.structure_key(pb)]
    lib = cd.library_dir(st['dir'], st['entry'], cd.compiler())
    assert derivative_compiler.main([st['dir'], st['entry']]) == 0
    before = open(os.path.join(lib, 'manifest.json')).read()
    assert derivative_compiler.main([st['dir'], st['entry']]) == 0
    assert open(os.path.join(lib, 'manifest.json')).read() == before
    assert not os.path.exists(lib + '.failed')
    assert [f for f in os.listdir(st['dir']) if '.tmp-' in f] == []
