"""The solver cache's size budget: least recently used entries go whole; the entry just
written and any entry being compiled stay; a load renews an entry's last use."""
import os

from toe_opt.collocation import cache_budget


def _entry(folder, key, mb, used_s, compiled=False, lock=False):
    main = folder / f'step-{key}.casadi'
    main.write_bytes(b'x' * int(mb * 1e6))
    os.utime(main, (used_s, used_s))
    if compiled:
        lib = folder / f'step-{key}-c-abc'
        lib.mkdir()
        (lib / 'hess_lag.so').write_bytes(b'y' * int(1e6))
        (folder / f'step-{key}-c-abc.log').write_text('compiled\n')
    if lock:
        (folder / f'step-{key}-c-abc.lock').write_text('1')


def test_oldest_entries_go_whole_until_the_folder_fits(tmp_path):
    _entry(tmp_path, 'aaa', 3, 1000, compiled=True)     # oldest: 4 MB with its C
    _entry(tmp_path, 'bbb', 3, 2000)
    _entry(tmp_path, 'ccc', 3, 3000)
    _entry(tmp_path, 'ddd', 3, 500)                      # the one just written: kept
    (tmp_path / '.step-eee.casadi.x1.tmp').write_bytes(b'z')   # a write in progress
    gone = cache_budget.enforce(str(tmp_path), keep='ddd', limit=int(8e6))
    assert gone == ['aaa', 'bbb']
    assert sorted(os.listdir(tmp_path)) == ['.step-eee.casadi.x1.tmp', 'step-ccc.casadi',
                                            'step-ddd.casadi']


def test_an_entry_being_compiled_is_kept_and_no_limit_deletes_nothing(tmp_path, monkeypatch):
    _entry(tmp_path, 'aaa', 3, 1000, lock=True)
    _entry(tmp_path, 'bbb', 3, 2000)
    assert cache_budget.enforce(str(tmp_path), keep='zzz', limit=int(1e6)) == ['bbb']
    assert 'step-aaa.casadi' in os.listdir(tmp_path)
    monkeypatch.setenv('TOETUNE_SOLVER_CACHE_MAX_MB', '0')
    assert cache_budget.enforce(str(tmp_path), keep='zzz') == []
    monkeypatch.setenv('TOETUNE_SOLVER_CACHE_MAX_MB', 'lots')
    assert cache_budget.max_bytes() == 0


def test_a_load_renews_last_use(tmp_path, monkeypatch):
    """Through the solver: a disk-cache load touches the entry, so it outlives older ones."""
    from toe_opt.collocation import ipopt_solver
    from toe_opt.collocation.transcription import SolveOptions, StepProblem
    from toe_opt.model.anthropometry import Anthropometry
    monkeypatch.setenv('TOETUNE_SOLVER_CACHE', str(tmp_path))
    monkeypatch.setattr(ipopt_solver, '_SOLVERS', {})
    monkeypatch.setattr(ipopt_solver, '_CODE', {})
    pb = StepProblem(Anthropometry.from_subject(1.83, 80.0, '7link'),
                     SolveOptions(nodes_per_domain=3))
    pb.derivative_functions()
    [name] = os.listdir(tmp_path)
    os.utime(tmp_path / name, (1000, 1000))
    monkeypatch.setattr(ipopt_solver, '_SOLVERS', {})
    pb2 = StepProblem(Anthropometry.from_subject(1.83, 80.0, '7link'),
                      SolveOptions(nodes_per_domain=3))
    pb2.derivative_functions()
    assert pb2.derivatives_from == 'disk cache'
    assert os.path.getmtime(tmp_path / name) > 1e9
