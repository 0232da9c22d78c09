#!/usr/bin/env bash
# scripts/test.sh [PYTEST ARGS...] — set up (quick when nothing changed), then run every test.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
exec python -m pytest tests "$@"
