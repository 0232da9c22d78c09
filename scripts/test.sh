#!/usr/bin/env bash
# scripts/test.sh [PYTEST ARGS...] — set up (quick when nothing changed), then run every test
# (the 15 slowest are listed at the end).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
# two test processes (one per core here; TOETUNE_TEST_WORKERS to change, 0 for one process);
# a file's tests stay in one process so its module fixtures are built once
workers="${TOETUNE_TEST_WORKERS:-2}"
if [[ "$workers" == 0 ]]; then
  exec python -m pytest tests "$@"
fi
exec python -m pytest tests -n "$workers" --dist loadfile "$@"
