#!/usr/bin/env bash
# Growth curves of the registration job, each from this one command:
# `pivotal register` (whole process: reading, checks, index, ICP, report) on
# the bumpy torus of bench_job, its wall time and peak RSS (/usr/bin/time),
# median of $RUNS runs, against sweep size at 10^6 triangles and against mesh
# size at 20 000 sweep points. Beside each, in the same run, the floor of
# reading the same files (`cat` into /dev/null: page cache to user space), so
# that a slow spell of the shared machine shows in both columns.
# `digitize`: sweep digitizing (bench_digitize, in memory) against the
# recording's length, beside reading the same poses, and the process's peak RSS.
# `study`: `pivotal run` on a study of N copies of configs/demo.json's subject
# (landmarks, sweep, registration; the tool calibrated once per study), with
# --jobs 1 and 2, --force: wall time and peak RSS.
# Needs a build with -DPIVOTAL_BUILD_BENCH=ON (bench_job writes the files).
# Usage: scripts/bench-growth.sh [sweep|mesh|digitize|study|all]
#   PIVOTAL_GROWTH_DIR (default /tmp/pivotal-growth) keeps the files between runs;
#   PIVOTAL_GROWTH_SWEEPS, PIVOTAL_GROWTH_TRIANGLES, RUNS (default 3) change the rows.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${PIVOTAL_BUILD_DIR:-$root/build}"
pivotal="$build/apps/pivotal"
job="$build/bench/bench_job"
digitize="$build/bench/bench_digitize"
dir="${PIVOTAL_GROWTH_DIR:-/tmp/pivotal-growth}"
runs="${RUNS:-3}"
sweeps="${PIVOTAL_GROWTH_SWEEPS:-1000 10000 100000 1000000}"
meshes="${PIVOTAL_GROWTH_TRIANGLES:-10000 100000 1000000 10000000}"
what="${1:-all}"
for tool in "$pivotal" "$job" "$digitize"; do
  [ -x "$tool" ] || { echo "missing $tool: build with -DPIVOTAL_BUILD_BENCH=ON" >&2; exit 1; }
done

# median of the numbers on stdin, one a line; empty lines are not numbers (the
# lists below end in one, which once counted as a zero: the mean of the two
# smallest of 3 runs, and half the run of 1)
median() { sort -g | awk 'NF {v[++n] = $1} END {print (n % 2) ? v[(n + 1) / 2] : (v[n / 2] + v[n / 2 + 1]) / 2}'; }

row() {  # triangles points
  local d="$dir/t$1-s$2"
  mkdir -p "$dir"
  if [ ! -f "$d/init.txt" ]; then
    PIVOTAL_BENCH_DIR="$d" PIVOTAL_BENCH_TRIANGLES="$1" PIVOTAL_BENCH_SWEEP="$2" \
      "$job" --benchmark_filter=BM_ReadBytes > "$dir/bench_job.log" 2>&1 ||
      { echo "bench_job could not write $d:" >&2; cat "$dir/bench_job.log" >&2; exit 1; }
  fi
  local walls="" rss="" floors="" t0 t1
  for _ in $(seq "$runs"); do
    /usr/bin/time -f "%e %M" -o "$d/time.txt" "$pivotal" register --sweep "$d/sweep.pcd" --mesh "$d/torus.stl" \
      --init "$d/init.txt" -o "$d/registration.json" > /dev/null 2> "$d/stderr.txt" ||
      { echo "pivotal register failed on $d:" >&2; cat "$d/stderr.txt" >&2; exit 1; }
    walls+="$(cut -d' ' -f1 "$d/time.txt") "
    rss+="$(cut -d' ' -f2 "$d/time.txt") "
    t0=$(date +%s.%N)
    cat "$d/torus.stl" "$d/sweep.pcd" > /dev/null
    t1=$(date +%s.%N)
    floors+="$(echo "$t1 - $t0" | bc -l) "
  done
  local wall mem floor iters
  wall=$(echo "$walls" | tr ' ' '\n' | median)
  mem=$(echo "$rss" | tr ' ' '\n' | median)
  floor=$(echo "$floors" | tr ' ' '\n' | median)
  iters=$(grep -o '"iterations": *[0-9]*' "$d/registration.json" | head -1 | grep -o '[0-9]*$' || echo "?")
  printf "| %s | %s | %.2f s | %.0f MB | %.3f s | %s |\n" "$1" "$2" "$wall" "$(echo "$mem / 1024" | bc -l)" \
    "$floor" "$iters"
}

header() {
  echo "| triangles | sweep points | \`pivotal register\` (median of $runs) | peak RSS | reading the files (\`cat\`) | ICP steps |"
  echo "|---:|---:|---:|---:|---:|---:|"
}

frames="${PIVOTAL_GROWTH_FRAMES:-100000 1000000 10000000}"
digitizeRow() {  # frames: CPU time per run of reading and of the sweep stage (3 runs each, bench_digitize's mean)
  mkdir -p "$dir"
  local out="$dir/digitize-$1.txt"
  PIVOTAL_BENCH_FRAMES="$1" /usr/bin/time -f "%M" -o "$dir/digitize-rss.txt" "$digitize" \
    --benchmark_filter='BM_ReadPoses/|BM_DigitizeSweep/huge_pages:1/' > "$out" 2> /dev/null
  local read sweep points
  read=$(awk '/^BM_ReadPoses\//{print $4}' "$out")
  sweep=$(awk '/^BM_DigitizeSweep/{print $4}' "$out")
  points=$(grep -o 'points=[0-9.]*[kM]*' "$out" | head -1 | cut -d= -f2)
  printf "| %s | %s ms | %s ms | %.2f | %s | %.0f MB |\n" "$1" "$read" "$sweep" "$(echo "$sweep / $read" | bc -l)" \
    "${points:-?}" "$(echo "$(cat "$dir/digitize-rss.txt") / 1024" | bc -l)"
}

subjects="${PIVOTAL_GROWTH_SUBJECTS:-1 4 16 64}"
studyRow() {  # subjects
  mkdir -p "$dir"
  local config="$dir/study-$1.json"
  python3 - "$root" "$1" "$config" "$dir/study-$1" << 'PY'
import json, sys
root, n, path, out = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
text = open(root + "/configs/demo.json").read().replace('"../', '"' + root + '/')
study = json.loads(text)
subject = study["subjects"][0]
study["subjects"] = [dict(subject, name="subject%03d" % i) for i in range(n)]
study["output"] = out
json.dump(study, open(path, "w"), indent=1)
PY
  local jobs line
  line="| $1 |"
  for jobs in 1 2; do
    local walls="" rss=""
    for _ in $(seq "$runs"); do
      /usr/bin/time -f "%e %M" -o "$dir/study-time.txt" "$pivotal" run "$config" --jobs "$jobs" --force -q \
        > /dev/null 2> "$dir/study-stderr.txt" || { cat "$dir/study-stderr.txt" >&2; exit 1; }
      walls+="$(cut -d' ' -f1 "$dir/study-time.txt") "
      rss+="$(cut -d' ' -f2 "$dir/study-time.txt") "
    done
    line+=" $(echo "$walls" | tr ' ' '\n' | median) s | $(echo "$(echo "$rss" | tr ' ' '\n' | median) / 1024" | bc) MB |"
  done
  echo "$line"
}

echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
if [ "$what" = study ] || [ "$what" = all ]; then
  echo "| subjects | --jobs 1 (median of $runs) | peak RSS | --jobs 2 | peak RSS |"
  echo "|---:|---:|---:|---:|---:|"
  for n in $subjects; do studyRow "$n"; done
fi
if [ "$what" = digitize ] || [ "$what" = all ]; then
  echo "| frames | reading the poses (CPU) | sweep digitizing (CPU) | ratio | points kept | peak RSS (the bench process) |"
  echo "|---:|---:|---:|---:|---:|---:|"
  for n in $frames; do digitizeRow "$n"; done
fi
if [ "$what" = sweep ] || [ "$what" = all ]; then
  header
  for n in $sweeps; do row 1000000 "$n"; done
fi
if [ "$what" = mesh ] || [ "$what" = all ]; then
  header
  for t in $meshes; do row "$t" 20000; done
fi
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
