#!/usr/bin/env bash
# The main job on the data pivotal ships: installs what is missing, builds,
# and runs the whole pipeline from configs/demo.json on the simulated
# recordings in testdata/ (pivot calibration with outliers, a landmark session
# registered to the phantom's model landmarks, a sweep with a moving
# reference), then prints where the report is and the estimated errors next to
# the true ones; then checks the calibrated tool before use against a second
# pivot recording and a bent tool's, and spin-calibrates its shaft. Fails when
# a stage or a quality gate fails, when an estimate disagrees with the truth,
# or when a check is wrong.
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
# Checking the tool before use (pivotal check): a second short recording of
# the same tool (15 s at 20 Hz) passes; one of the tool with its tip bent
# 1.5 mm sideways fails. The checks go to a copy of the run's tool file.
checks="$out/check"
mkdir -p "$checks"
cp "$out/phantom/calibration/tool.json" "$checks/tool.json"
noise=(--samples 300 --rate-hz 20 --position-noise-mm 0.15 --orientation-noise-deg 0.1)
"$bin" simulate pivot -o "$checks/same.igs.mha" "${noise[@]}" --seed 2027 >/dev/null
"$bin" simulate pivot -o "$checks/bent.igs.mha" "${noise[@]}" --tip-offset-mm -12.5 4.5 -158.0 --seed 2028 >/dev/null
if ! "$bin" check "$checks/tool.json" "$checks/same.igs.mha" -q; then
  echo "demo: the check of the unchanged tool failed" >&2
  exit 1
fi
if "$bin" check "$checks/tool.json" "$checks/bent.igs.mha" -q; then
  echo "demo: the check passed a tool whose tip was bent by 1.5 mm" >&2
  exit 1
fi
echo "tool check:  the unchanged tool passed, the bent one failed (history: $checks/tool.json)"
# Spin calibration: five seconds of turning the same tool about its shaft (its
# sensor 15 degrees off the shaft's line) give the tip frame; the shaft found
# must be within 4 sigma of the true one.
"$bin" simulate pivot -o "$checks/spin.igs.mha" --truth "$checks/spin-truth.json" --motion spin --samples 100 \
  --rate-hz 20 --position-noise-mm 0.15 --orientation-noise-deg 0.1 --shaft-direction -0.335 0.081 -0.939 \
  --seed 2029 >/dev/null
"$bin" calibrate "$checks/spin.igs.mha" --method spin --tool-file "$checks/tool.json" -q \
  -o "$checks/tool-with-shaft.json" -o "$checks/stylus-with-shaft.xml"
flat() { tr -d ' \n' <"$1"; }
axis=$(flat "$checks/tool-with-shaft.json" | grep -o '"axis_sensor":\[[^]]*\]' | sed 's/.*\[//; s/\]//')
sd=$(flat "$checks/tool-with-shaft.json" | grep -o '"axis_sd_deg":[^,}]*' | cut -d: -f2)
true_axis=$(flat "$checks/spin-truth.json" | grep -o '"shaft_direction":\[[^]]*\]' | sed 's/.*\[//; s/\]//')
if ! angle=$(awk -v a="$axis" -v t="$true_axis" -v sd="$sd" 'BEGIN {
  split(a, x, ","); split(t, y, ",")
  d = x[1] * y[1] + x[2] * y[2] + x[3] * y[3]
  c1 = x[2] * y[3] - x[3] * y[2]; c2 = x[3] * y[1] - x[1] * y[3]; c3 = x[1] * y[2] - x[2] * y[1]
  deg = atan2(sqrt(c1 * c1 + c2 * c2 + c3 * c3), d) * 45 / atan2(1, 1)
  printf "%.4f deg from the true shaft (1 sigma %.4f deg)", deg, sd
  exit !(deg < 4 * sd)
}'); then
  echo "demo: the spin calibration's shaft is off: $angle" >&2
  exit 1
fi
echo "spin:        the shaft found is $angle (tip frame: $checks/tool-with-shaft.json)"
echo "demo: every stage passed and every estimate agrees with the truth"
