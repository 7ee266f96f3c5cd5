#!/usr/bin/env bash
# Before/after of one benchmark in one session: builds the benchmark at an
# older revision in a git worktree (ccache makes that quick when the older
# objects were built before), then runs the older binary and the current
# build's one alternately, so that a slow spell of the shared machine hits
# both alike. Prints, per row and binary, the best items/s, the least wall
# time and the least CPU time over the repetitions, and the load average
# after each round.
# Usage: scripts/bench-ab.sh OLD_REV BENCH [FILTER]
#   ROUNDS (default 2) and REPS (default 3) set the alternation;
#   PIVOTAL_AB_DIR (default /tmp/pivotal-ab) holds the older worktree.
# Example: scripts/bench-ab.sh 0428def bench_closest 'BM_Closest1M/0/|Build1M/0'
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
[ "$#" -ge 2 ] || { sed -n '2,12p' "$0" >&2; exit 2; }
old_rev="$1" bench="$2" filter="${3:-.}"
rounds="${ROUNDS:-2}" reps="${REPS:-3}"
new_bin="${PIVOTAL_BUILD_DIR:-$root/build}/bench/$bench"
[ -x "$new_bin" ] || { echo "missing $new_bin: build with -DPIVOTAL_BUILD_BENCH=ON" >&2; exit 1; }
dir="${PIVOTAL_AB_DIR:-/tmp/pivotal-ab}/$(git -C "$root" rev-parse --short "$old_rev")"
if [ ! -d "$dir" ]; then
  mkdir -p "$(dirname "$dir")"
  git -C "$root" worktree add -q --detach "$dir" "$old_rev"
fi
PIVOTAL_BUILD_DIR="$dir/build" bash "$dir/scripts/build.sh" -DPIVOTAL_BUILD_BENCH=ON -- "$bench" > "$dir/build.log" 2>&1 ||
  { echo "could not build $bench at $old_rev (see $dir/build.log)" >&2; exit 1; }
old_bin="$dir/build/bench/$bench"

run() {  # label binary
  "$2" --benchmark_filter="$filter" --benchmark_repetitions="$reps" --benchmark_format=csv 2>/dev/null |
    grep '^"' | grep -v '_mean"\|_median"\|_stddev"\|_cv"' |
    awk -F, -v v="$1" '{
      n = $1; gsub(/"/, "", n); gsub(/\/process_time|\/iterations:[0-9]+|\/real_time/, "", n)
      if ($7 + 0 > best[n]) best[n] = $7 + 0
      if (!(n in wall) || $3 + 0 < wall[n]) wall[n] = $3 + 0
      if (!(n in cpu) || $4 + 0 < cpu[n]) cpu[n] = $4 + 0
      unit[n] = $5
    } END {
      for (n in wall) printf "%-8s %-44s %9.3f M/s  wall %9.1f  cpu %9.1f %s\n", v, n, best[n] / 1e6, wall[n], cpu[n], unit[n]
    }' | sort -k2,2
}
for r in $(seq "$rounds"); do
  run "$old_rev" "$old_bin"
  run current "$new_bin"
  echo "  round $r, load average $(cut -d' ' -f1-3 /proc/loadavg)"
done
