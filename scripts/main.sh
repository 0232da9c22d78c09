#!/usr/bin/env bash
# Set up (scripts/setup.sh, idempotent) and run the main job: the 9-link step optimisation
# for the nominal subject (1.83 m, 80 kg) from the built-in guess, printing the Table 3-like
# summary and the per-domain toe stiffness, with the solution and figures in out/.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
mkdir -p "$ROOT/out"
exec "$ROOT/scripts/run" toe_opt solve --model 9link --height 1.83 --mass 80 \
    --json "$ROOT/out/step_9link.json" --plot "$ROOT/out" --quiet "$@"
