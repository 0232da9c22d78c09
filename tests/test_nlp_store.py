"""The on-disk derivative store: filled by one process, used by the next, damage ignored."""
import glob
import os
import subprocess
import sys

PROBE = r'''
import sys, time
from toe_opt import nlp_store
from toe_opt.anthropometry import Anthropometry
from toe_opt.reference import builtin_guess
from toe_opt.transcription import SolveOptions, StepProblem
loaded = []
orig = nlp_store.load
def spy(key):
    r = orig(key)
    loaded.append(r is not None)
    return r
nlp_store.load = spy
pb = StepProblem(Anthropometry.from_subject(1.83, 80.0, '7link'), SolveOptions())
builtin_guess(pb)
traj, st = pb.solve()
print(loaded[0], st['success'], repr(st['cost']))
'''


def _run(store):
    env = dict(os.environ, TOETUNE_NLP_CACHE=str(store))
    r = subprocess.run([sys.executable, '-c', PROBE], env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    used, ok, cost = r.stdout.split()
    return used == 'True', ok == 'True', float(cost)


def test_second_process_uses_the_store_and_gets_the_same_answer(tmp_path):
    used, ok, cost = _run(tmp_path)
    assert not used and ok
    files = glob.glob(str(tmp_path / '*.casadi.z'))
    assert len(files) == 3                      # Hessian, constraint Jacobian, gradient
    used, ok, again = _run(tmp_path)
    assert used and ok and again == cost
    # a damaged entry is ignored (rebuilt), never trusted
    hess = next(f for f in files if 'hess' in f)
    with open(hess, 'r+b') as f:
        f.truncate(os.path.getsize(hess) // 2)
    used, ok, third = _run(tmp_path)
    assert not used and ok and third == cost
