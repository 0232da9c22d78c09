#!/usr/bin/env bash
# scripts/test.sh [PYTEST ARGS...] — set up (quick when nothing changed), then run every test
# (the 15 slowest of each phase are listed at the end).
#
# Two phases:
#  1. every test not marked `serial`, in TOETUNE_TEST_WORKERS processes (pytest-xdist; default:
#     the cores, at most 4). A file's tests share one process (`--dist loadfile`) so its module
#     fixtures are built once; each process has its own ROS domain (tests/conftest.py).
#     Files go out longest first (tests/file_durations.json, see tests/conftest.py).
#  2. the tests marked `serial` (live replays whose timing is asserted), one process, alone
#     on the machine.
# TOETUNE_TEST_WORKERS=1 runs phase 1 in one process too. With PYTEST ARGS (a file, -k ...)
# both phases get them; a phase that selects nothing is not a failure.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh" || exit 1
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
cores="$(nproc 2>/dev/null || echo 1)"
workers="${TOETUNE_TEST_WORKERS:-$(( cores < 4 ? cores : 4 ))}"
# numpy's BLAS threads beside N test processes only oversubscribe the cores
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1

run_phase() {   # run_phase NAME PYTEST-ARGS... -> 0 passed or nothing selected, else pytest's
  local name="$1"; shift
  echo "[test] phase $name: pytest $*"
  python -m pytest "$@"
  local rc=$?
  [[ $rc == 5 ]] && rc=0          # no tests selected in this phase
  return $rc
}

start=$SECONDS
if [[ "$workers" -gt 1 ]]; then
  run_phase "1 (${workers} processes)" -m "not serial" -n "$workers" --dist loadfile \
    --no-loadscope-reorder "$@"
else
  run_phase "1 (one process)" -m "not serial" "$@"
fi
rc1=$?
run_phase "2 (serial)" -m serial "$@"
rc2=$?
echo "[test] phase 1 exit $rc1, phase 2 exit $rc2; $(( (SECONDS - start) / 60 )) min $(( (SECONDS - start) % 60 )) s after set-up"
[[ $rc1 == 0 && $rc2 == 0 ]]
