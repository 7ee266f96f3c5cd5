#!/usr/bin/env bash
# Runs every libFuzzer target in the sanitizer tree (scripts/sanitize.sh builds
# it): first over its seed corpus, then for a fixed number of runs with a fixed
# seed, so the verdict changes only with the code. Fails on any crash, leak or
# timeout. Seeds: fuzz/seeds/<target>/ (made by the project) plus the real
# recordings in ../shared/data when present (read in place, never copied
# into the project).
#
# Fuzz longer:  FUZZ_RUNS=0 FUZZ_SECONDS=600 bash scripts/fuzz.sh   (0 runs = no limit)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${PIVOTAL_FUZZ_BUILD_DIR:-$root/build-asan}"
shared="${PIVOTAL_SHARED_DATA:-$root/../shared/data}"
runs="${FUZZ_RUNS:-5000}"
seconds="${FUZZ_SECONDS:-0}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# Extra seeds from the real data (and, for the config loader, the example
# configs in configs/), one "SELECTOR PATH" a line: targets whose
# first input byte picks the format get that byte in front of the file
# (SELECTOR as octal escape, "-" for none; fuzz_table gets a layout line).
seed_shared() {
  case "$1" in
    fuzz_plus) for f in "$shared"/plus/*.mha; do [ -f "$f" ] && echo "- $f"; done ;;
    fuzz_table) for f in "$shared"/lsqrrecipes/*.txt; do [ -f "$f" ] && echo "layout $f"; done ;;
    fuzz_markups) for f in "$shared"/plus/*.fcsv; do [ -f "$f" ] && echo "\\001 $f"; done ;;
    fuzz_landmarks) for f in "$shared"/plus/*.fcsv; do [ -f "$f" ] && echo "\\001 $f"; done ;;
    fuzz_mesh) for f in "$shared"/plus/*.stl; do [ -f "$f" ] && echo "\\000 $f"; done ;;
    fuzz_config) for f in "$root"/configs/*.json; do [ -f "$f" ] && echo "- $f"; done ;;
    *) ;;
  esac
}

# Runs per target: the mesh path goes through PCL/VTK and costs more a run.
runs_of() {
  case "$1" in
    fuzz_mesh) echo "${FUZZ_MESH_RUNS:-2000}" ;;
    *) echo "$runs" ;;
  esac
}

status=0
summary=""
for bin in "$build"/fuzz/fuzz_*; do
  [ -x "$bin" ] || continue
  name="$(basename "$bin")"
  corpus="$work/$name"
  mkdir -p "$corpus"
  if [ -d "$root/fuzz/seeds/${name#fuzz_}" ]; then cp "$root/fuzz/seeds/${name#fuzz_}"/* "$corpus"/ 2>/dev/null || true; fi
  if [ -d "$root/fuzz/regressions/${name#fuzz_}" ]; then cp "$root/fuzz/regressions/${name#fuzz_}"/* "$corpus"/ 2>/dev/null || true; fi
  while read -r selector f; do
    [ -n "$f" ] || continue
    out="$corpus/shared_$(basename "$f")"
    case "$selector" in
      -) cp "$f" "$out" ;;
      layout) { echo "x,y,z,qx,qy,qz,qw"; cat "$f"; } > "$out" ;;  # the table target reads its layout first
      *) { printf "$selector"; cat "$f"; } > "$out" ;;
    esac
  done < <(seed_shared "$name")
  target_runs="$(runs_of "$name")"
  args=(-seed=1 -max_len=262144 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1)
  [ "$target_runs" != 0 ] && args+=(-runs="$target_runs")
  [ "$seconds" != 0 ] && args+=(-max_total_time="$seconds")
  echo "== $name: corpus $(ls "$corpus" | wc -l) files, ${target_runs} runs"
  started="$(date +%s)"
  if ! "$bin" "${args[@]}" "$corpus" > "$work/$name.log" 2>&1; then
    echo "FUZZ FAILURE in $name:"; tail -60 "$work/$name.log"; status=1
  else
    grep -E 'stat::number_of_executed_units|stat::peak_rss_mb' "$work/$name.log" | sed "s/^/  $name /" || true
    summary="$summary ${name#fuzz_}=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/$name.log")"
    echo "  $name seconds: $(( $(date +%s) - started ))"
  fi
done
# One line for CI logs: executions per target (corpus replay included).
echo "fuzz summary (executions per target):$summary"
exit $status
