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
runs="${FUZZ_RUNS:-20000}"
seconds="${FUZZ_SECONDS:-0}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

seed_shared() {  # target -> extra seed files from the real data
  case "$1" in
    fuzz_plus) ls "$shared"/plus/*.mha 2>/dev/null || true ;;
    fuzz_table) for f in "$shared"/lsqrrecipes/*.txt; do [ -f "$f" ] && echo "$f"; done ;;
    fuzz_landmarks) ls "$shared"/plus/*.fcsv 2>/dev/null || true ;;
    *) ;;
  esac
}

status=0
for bin in "$build"/fuzz/fuzz_*; do
  [ -x "$bin" ] || continue
  name="$(basename "$bin")"
  corpus="$work/$name"
  mkdir -p "$corpus"
  if [ -d "$root/fuzz/seeds/${name#fuzz_}" ]; then cp "$root/fuzz/seeds/${name#fuzz_}"/* "$corpus"/ 2>/dev/null || true; fi
  if [ -d "$root/fuzz/regressions/${name#fuzz_}" ]; then cp "$root/fuzz/regressions/${name#fuzz_}"/* "$corpus"/ 2>/dev/null || true; fi
  while IFS= read -r f; do
    [ -n "$f" ] || continue
    if [ "$name" = fuzz_table ]; then
      # The table target reads its layout from the first line.
      { echo "x,y,z,qx,qy,qz,qw"; cat "$f"; } > "$corpus/shared_$(basename "$f")"
    elif [ "$name" = fuzz_landmarks ]; then
      # The landmark target reads the format from the first byte (1: .fcsv).
      { printf '\001'; cat "$f"; } > "$corpus/shared_$(basename "$f")"
    else
      cp "$f" "$corpus/shared_$(basename "$f")"
    fi
  done < <(seed_shared "$name")
  args=(-seed=1 -max_len=262144 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1)
  [ "$runs" != 0 ] && args+=(-runs="$runs")
  [ "$seconds" != 0 ] && args+=(-max_total_time="$seconds")
  echo "== $name: corpus $(ls "$corpus" | wc -l) files, ${runs} runs"
  if ! "$bin" "${args[@]}" "$corpus" > "$work/$name.log" 2>&1; then
    echo "FUZZ FAILURE in $name:"; tail -60 "$work/$name.log"; status=1
  else
    grep -E 'stat::number_of_executed_units|stat::peak_rss_mb' "$work/$name.log" | sed "s/^/  $name /" || true
  fi
done
exit $status
