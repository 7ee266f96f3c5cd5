#!/usr/bin/env bash
# The main job on the data pivotal ships: installs what is missing, builds,
# and calibrates the simulated pivot recording in testdata/, printing the
# result next to the truth the simulator recorded.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/install-deps.sh"
bash "$root/scripts/build.sh" -- pivotal
out="$root/out/demo"
mkdir -p "$out"
bin="${PIVOTAL_BUILD_DIR:-$root/build}/apps/pivotal"
set +e
"$bin" calibrate "$root/testdata/pivot_demo.igs.mha" --tool Stylus \
  -o "$out/tool.json" -o "$out/stylus.xml" --report "$out/report.json"
code=$?
set -e
echo
echo "tool file:   $out/tool.json"
echo "PLUS XML:    $out/stylus.xml"
echo "report:      $out/report.json"
echo "truth:       $root/testdata/pivot_demo.truth.json"
grep -E '"(tip_offset_mm|pivot_point_mm)"' -A 4 "$root/testdata/pivot_demo.truth.json" | tr -s ' \n' ' ' | sed 's/--/\n/g'
echo
exit $code
