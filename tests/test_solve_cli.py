"""``toe_opt solve``: gait-formulation arguments are checked before any solver is built."""
import subprocess
import sys

import pytest


@pytest.mark.parametrize('args, text', [
    (['--speed', '9'], 'speed_m_s must be 0'),
    (['--speed', 'nan'], 'speed_m_s must be 0'),
    (['--sequence', 'sideways'], "unknown contact sequence 'sideways'"),
    (['--model', '7link', '--sequence', 'ho-after-lhs'], 'for the 7link model'),
])
def test_bad_gait_arguments_are_one_line_and_exit_2(args, text):
    r = subprocess.run([sys.executable, '-m', 'toe_opt.solve_cli', *args],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stdout + r.stderr
    err = r.stderr.strip()
    assert err.startswith('solve: error:') and text in err and len(err.splitlines()) == 1
