#!/usr/bin/env bash
# The main job on the data pivotal ships: installs what is missing, builds,
# and runs the whole pipeline from configs/demo.json on the simulated
# recordings in testdata/ (pivot calibration with outliers, a landmark session
# registered to the phantom's model landmarks, a sweep with a moving
# reference), then prints where the report is and the estimated errors next to
# the true ones. Fails when a stage or a quality gate fails, or when an
# estimate disagrees with the truth.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
PIVOTAL_NO_TEST_PACKAGES=1 bash "$root/scripts/install-deps.sh"
bash "$root/scripts/build.sh" -- pivotal
out="$root/out/demo"
bin="${PIVOTAL_BUILD_DIR:-$root/build}/apps/pivotal"
set +e
"$bin" run "$root/configs/demo.json" --out "$out" --force
code=$?
set -e
truth="$out/phantom/truth.json"
echo
echo "report:      $out/phantom/report.html   (study index: $out/index.html)"
echo "provenance:  $out/phantom/run.json"
echo "truth check: $truth"
if [ -f "$truth" ]; then
  # Estimated vs true, one line each (the report shows them side by side).
  grep -E '"(tip_offset_error_mm|tip_offset_estimated_sd_mm|rms_error_mm|rms_estimated_sd_mm|true_tre_rms_mm|all_within_tolerance)"' \
    "$truth" | sed 's/^ */  /; s/,$//'
fi
if [ "$code" -ne 0 ]; then
  echo "demo: pivotal run failed (exit $code)" >&2
  exit "$code"
fi
if ! grep -q '"all_within_tolerance": true' "$truth"; then
  echo "demo: an estimate disagrees with the truth (see $truth)" >&2
  exit 1
fi
echo "demo: every stage passed and every estimate agrees with the truth"
