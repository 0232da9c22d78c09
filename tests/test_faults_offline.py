"""Bad-input catalogue of the offline tools (the installed CLIs): an unusable input or
argument gives a non-zero exit and one line naming the file and the problem, never a
traceback and never output that looks valid; temporary files never follow planted links."""
import os
import subprocess

import pytest

from ros_helpers import REPO_ROOT

RUN = os.path.join(REPO_ROOT, 'scripts', 'run')
FIX = os.path.join(REPO_ROOT, 'tests', 'fixtures')
TRC = os.path.join(FIX, 'opensim_walk', 'subject01_walk1.trc')
MOT = os.path.join(FIX, 'opensim_walk', 'subject01_walk1_grf.mot')


def _run(*args, timeout=120):
    return subprocess.run([RUN, 'gait_analysis', *args], capture_output=True, text=True,
                          timeout=timeout)


def _clean_failure(r, code=None):
    assert r.returncode != 0 and (code is None or r.returncode == code), (r.returncode, r.stderr)
    assert 'Traceback' not in r.stderr + r.stdout, r.stderr


@pytest.fixture(scope='module')
def walk(tmp_path_factory):
    d = tmp_path_factory.mktemp('walk')
    bag = str(d / 'walk')
    r = _run('import_trc', TRC, '--grf', MOT, '--out', bag)
    assert r.returncode == 0, r.stderr
    mcap = str(d / 'walk_mcap')
    r = _run('import_trc', TRC, '--grf', MOT, '--out', mcap, '--storage', 'mcap')
    assert r.returncode == 0, r.stderr
    return d, bag, mcap


@pytest.mark.parametrize('args', [
    ['--plate-side', 'plate_0'], ['--plate-side', '=up'], ['--plate-side', 'plate_0=up'],
    ['--threshold', 'nan'], ['--threshold', '-5'], ['--threshold', '1e9']])
def test_detect_events_refuses_bad_arguments(walk, args):
    _, bag, _ = walk
    _clean_failure(_run('detect_events', bag, *args), 2)


def test_detect_events_output_errors_and_damaged_bags(walk, tmp_path):
    d, bag, mcap = walk
    r = _run('detect_events', bag, '--json', '/proc/nope/x.json')
    _clean_failure(r, 1)
    assert 'cannot write' in r.stderr
    existing = tmp_path / 'ev'
    assert _run('detect_events', bag, '--events-bag', str(existing)).returncode == 0
    r = _run('detect_events', bag, '--events-bag', str(existing))
    _clean_failure(r, 1)
    # 4 kB scrambled in the middle of the MCAP file
    f = next(os.path.join(mcap, n) for n in os.listdir(mcap) if n.endswith('.mcap'))
    data = bytearray(open(f, 'rb').read())
    mid = len(data) // 2
    data[mid:mid + 4096] = os.urandom(4096)
    broken = tmp_path / 'broken_mcap'
    broken.mkdir()
    for n in os.listdir(mcap):
        src = os.path.join(mcap, n)
        (broken / n).write_bytes(bytes(data) if src == f else open(src, 'rb').read())
    out = tmp_path / 'broken.json'
    r = _run('detect_events', str(broken), '--json', str(out))
    _clean_failure(r)
    assert not out.exists() or out.read_text().strip() != '[]'


def test_one_frame_and_malformed_recordings(tmp_path):
    lines = open(TRC).read().splitlines()
    one = tmp_path / 'one.trc'
    one.write_text('\n'.join(lines[:7]) + '\n')             # header + a single frame
    r = _run('import_trc', str(one), '--grf', MOT, '--out', str(tmp_path / 'one'))
    if r.returncode == 0:
        _clean_failure(_run('detect_events', str(tmp_path / 'one')))
    else:
        _clean_failure(r, 2)
    mot = open(MOT).read().splitlines()
    end = next(i for i, ln in enumerate(mot) if ln.strip().lower() == 'endheader')
    bad = tmp_path / 'bad.mot'
    bad.write_text('\n'.join(mot[:end + 3] + [mot[end + 3].rsplit(maxsplit=1)[0]]
                             + mot[end + 4:]) + '\n')                   # a missing cell
    r = _run('import_trc', TRC, '--grf', str(bad), '--out', str(tmp_path / 'b1'))
    _clean_failure(r, 2)
    assert f'line {end + 4}' in r.stderr
    bad.write_text('\n'.join(mot[:end + 2] + ['text ' + mot[end + 2]] + mot[end + 3:]) + '\n')
    _clean_failure(_run('import_trc', TRC, '--grf', str(bad), '--out', str(tmp_path / 'b2')), 2)


@pytest.mark.parametrize('args', [['--steps', '-3'], ['--marker-rate', '-100'],
                                  ['--marker-rate', '0'], ['--marker-noise-mm', 'nan']])
def test_synth_bag_refuses_impossible_recordings(tmp_path, args):
    r = _run('synth_bag', '--out', str(tmp_path / 'x'), *args)
    _clean_failure(r, 2)
    assert not (tmp_path / 'x').exists()


def test_temporary_files_never_follow_a_planted_symlink(walk, tmp_path):
    _, bag, _ = walk
    victim = tmp_path / 'victim'
    victim.write_text('precious')
    out = tmp_path / 'out.json'
    os.symlink(victim, str(out) + '.tmp')
    assert _run('detect_events', bag, '--json', str(out)).returncode == 0
    assert victim.read_text() == 'precious'
    assert out.is_file() and not out.is_symlink() and out.read_text().startswith('[')
    # the solution cache's files too
    from toe_opt.solutions.reference import load_reference
    from toe_opt.model.walker import Walker
    sol = load_reference('7link')
    target = tmp_path / 'sol.json'
    for planted in ('sol.json.tmp', 'sol.tmp.npz', 'sol.npz.tmp'):
        os.symlink(victim, tmp_path / planted)
    sol.save(str(target), Walker(sol.params))
    assert victim.read_text() == 'precious'
    assert target.is_file() and not target.is_symlink()
    assert not any(n.startswith('.sol.') for n in os.listdir(tmp_path))   # no leftovers
