#!/usr/bin/env bash
# Set up (scripts/setup.sh, idempotent) and run the main job, the toe tuning for the nominal
# subject (1.83 m, 80 kg):
#   1. the verified 9-link step with a variable-stiffness toe (k_n >= 0 per gait domain),
#      from the shipped per-domain reference (re-solved and re-verified; from another toe
#      model's reference IPOPT needed minutes here);
#   2. J(k), the optimal effort against a passive toe spring, with the free-k optimum k*,
#      the recommended spring and the model's predictions for the study's five springs,
#      compared with the experiment;
#   3. the HTML report of both and of the study's statistics: out/report/index.html.
# Exit status: 0 when the solve is verified and the report written (the spring curve reports
# its unverified points itself), else the first failure's.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh" || exit $?
OUT="$ROOT/out"
mkdir -p "$OUT"
STUDY="$ROOT/../shared/data/toe_experiment"
[ -d "$STUDY" ] || STUDY="$ROOT/tests/fixtures/toe_experiment"   # the clone's own copy
status=0
"$ROOT/scripts/run" toe_opt solve --model 9link --toe per-domain --height 1.83 --mass 80 \
    --json "$OUT/step_9link.json" --plot "$OUT" --quiet "$@" ||
  status=$?
"$ROOT/scripts/run" toe_opt spring_curve --height 1.83 --mass 80 --study "$STUDY" \
    --json "$OUT/spring_curve.json" --plot "$OUT"
s=$?
if [ $s = 1 ]; then        # the curve is complete; some points are honestly unverified
  echo "main: spring curve written; not every grid point passed verification (see the report)"
elif [ $s != 0 ] && [ $status = 0 ]; then
  status=$s
fi
"$ROOT/scripts/run" gait_analysis report --out "$OUT/report" --solution "$OUT/step_9link.json" \
    --spring-curve "$OUT/spring_curve.json" --experiment "$STUDY" ||
  { s=$?; [ $status = 0 ] && status=$s; }
exit $status
