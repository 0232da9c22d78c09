"""Test-session wide settings: isolate ROS 2 traffic of this run."""
import os
import random
import sqlite3

import pytest

# One DDS domain per test run (not per test: executables launched by tests inherit it),
# and discovery restricted to this host, so parallel runs and other machines never mix.
# Under pytest-xdist every worker gets its own domain: a base drawn from the run's id (shared
# by its workers), plus the worker's number.
_worker = os.environ.get('PYTEST_XDIST_WORKER', '')
_run = os.environ.get('PYTEST_XDIST_TESTRUNUID') or str(os.getpid())
# (the controller process loads this file too, before it starts the workers: a worker
# replaces the domain it inherited)
if _worker[2:].isdigit():
    os.environ['ROS_DOMAIN_ID'] = str(random.Random(_run).randint(1, 90) + int(_worker[2:]))
else:
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.Random(_run).randint(1, 90)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.join(os.path.dirname(REPO_ROOT), 'shared')
# one solver build per test session: every test and every executable it starts shares the
# derivative cache of this checkout (toe_opt.collocation.solver_cache)
os.environ.setdefault('TOETUNE_SOLVER_CACHE', os.path.join(REPO_ROOT, '.cache', 'solvers'))


@pytest.fixture
def repo_root():
    return REPO_ROOT


@pytest.fixture
def shared_dir():
    if not os.path.isdir(SHARED):
        pytest.skip('../shared is not beside this checkout')
    return SHARED


@pytest.fixture
def foreign_sqlite(tmp_path):
    """An SQLite file that is not ours (a rosbag2 ``.db3`` look-alike) [path]."""
    path = tmp_path / 'walk_0.db3'
    con = sqlite3.connect(path)
    con.execute('CREATE TABLE messages (id INTEGER PRIMARY KEY, data BLOB)')
    con.commit()
    con.close()
    return path
