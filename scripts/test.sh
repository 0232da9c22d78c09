#!/usr/bin/env bash
# scripts/test.sh [PYTEST ARGS...] — set up (quick when nothing changed), then run every test
# (the 15 slowest are listed at the end).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
# one test process; TOETUNE_TEST_WORKERS=N runs N (pytest-xdist, a file's tests in one process
# so its module fixtures are built once, a ROS domain per process). Not the default: with two
# processes on two cores the suite took 12 min 53 s here but the replay test's publisher failed
# under the load ("cannot publish data") once in two runs
workers="${TOETUNE_TEST_WORKERS:-0}"
if [[ "$workers" == 0 ]]; then
  exec python -m pytest tests "$@"
fi
exec python -m pytest tests -n "$workers" --dist loadfile "$@"
