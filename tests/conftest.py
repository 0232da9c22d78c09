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
# no background C compiles of the derivatives (a fresh checkout's cache would start one per
# NLP structure beside the tests); test_compiled_derivatives turns them on for itself
os.environ['TOETUNE_COMPILE'] = 'off'
# the model study solves in every test unless a test gives it a cache of its own
os.environ['TOETUNE_STUDY_CACHE'] = 'off'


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


# --- test files in order of their measured duration (longest first) -------------------------
# pytest-xdist's `--dist loadfile` hands out whole files in collection order (scripts/test.sh
# passes --no-loadscope-reorder); a long file handed out last keeps one process busy while
# the others idle, so the longest go first. tests/file_durations.json holds each file's
# seconds (setup + call + teardown of its tests) from a full run; a file not in it counts as
# long (new files are often end-to-end) until the table is rewritten:
#   TOETUNE_FILE_DURATIONS=tests/file_durations.json scripts/test.sh
DURATIONS = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'file_durations.json')
_UNKNOWN_S = 60.0


def _file_durations() -> dict:
    import json
    try:
        with open(DURATIONS) as f:
            return {k: float(v) for k, v in json.load(f)['seconds'].items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return {}


def _file_of(nodeid: str) -> str:
    return os.path.basename(nodeid.split('::')[0])


def pytest_collection_modifyitems(config, items):
    seconds = _file_durations()
    order = {}
    for i, it in enumerate(items):
        order.setdefault(_file_of(it.nodeid), i)
    # stable: within a file the tests keep their order
    items.sort(key=lambda it: (-seconds.get(_file_of(it.nodeid), _UNKNOWN_S),
                               order[_file_of(it.nodeid)]))


_spent: dict = {}


def pytest_runtest_logreport(report):
    # on the xdist controller this sees every worker's reports too
    f = _file_of(report.nodeid)
    _spent[f] = _spent.get(f, 0.0) + report.duration


def pytest_sessionfinish(session):
    out = os.environ.get('TOETUNE_FILE_DURATIONS')
    if not out or os.environ.get('PYTEST_XDIST_WORKER') or not _spent:
        return
    import json
    from toe_opt.atomic_file import atomic_write_text
    from toe_opt.machine import cpu_name
    old = _file_durations() if os.path.abspath(out) == DURATIONS else {}
    old.update({k: round(v, 1) for k, v in _spent.items()})        # phase 2 adds its files
    doc = {'measured_on': f'{os.cpu_count()} cores, {cpu_name()}',
           'seconds': dict(sorted(old.items(), key=lambda kv: -kv[1]))}
    atomic_write_text(out, json.dumps(doc, indent=1) + '\n')
