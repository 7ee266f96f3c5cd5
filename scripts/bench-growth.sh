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
# Usage: scripts/bench-growth.sh [sweep|mesh|digitize|study|all] [--data DIR]
#   PIVOTAL_GROWTH_DIR (default /tmp/pivotal-growth) keeps the files between runs;
#   PIVOTAL_GROWTH_SWEEPS, PIVOTAL_GROWTH_TRIANGLES, PIVOTAL_GROWTH_FRAMES,
#   PIVOTAL_GROWTH_SUBJECTS, RUNS (default 3) change the rows.
# Besides the tables it prints, each curve's rows go to DIR/<curve>.tsv (default
# DIR: PIVOTAL_GROWTH_DIR), the figures as printed, for scripts/plot-growth.py:
#   bash scripts/bench-growth.sh all --data docs/images/growth-data && python3 scripts/plot-growth.py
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
what=all
data="$dir"
while [ $# -gt 0 ]; do
  case "$1" in
    --data) data="${2:?--data needs a directory}"; shift 2 ;;
    --data=*) data="${1#--data=}"; shift ;;
    sweep | mesh | digitize | study | all) what="$1"; shift ;;
    *) echo "usage: $0 [sweep|mesh|digitize|study|all] [--data DIR]" >&2; exit 2 ;;
  esac
done
# Only the binaries the chosen curves run.
needed=("$pivotal")
case "$what" in
  sweep | mesh) needed+=("$job") ;;
  digitize) needed=("$digitize") ;;
  all) needed+=("$job" "$digitize") ;;
esac
for tool in "${needed[@]}"; do
  [ -x "$tool" ] || { echo "missing $tool: build with -DPIVOTAL_BUILD_BENCH=ON" >&2; exit 1; }
done

# The curve's rows as tab-separated values: beginTsv NAME COLUMN..., tsvRow VALUE..., endTsv.
# endTsv puts a first line "# NAME: date UTC, load average at start-end, commit, RUNS"
# above the column names and moves the file to $data/NAME.tsv.
tsv="" tsvName="" tsvLoad=""
beginTsv() {
  mkdir -p "$data"
  tsvName="$1"
  shift
  tsv="$data/$tsvName.tsv.part"
  tsvLoad=$(cut -d' ' -f1 /proc/loadavg)
  (IFS=$'\t'; echo "$*") > "$tsv"
}
tsvRow() { (IFS=$'\t'; echo "$*") >> "$tsv"; }
endTsv() {
  local load commit
  load=$(printf "%s\n%s\n" "$tsvLoad" "$(cut -d' ' -f1 /proc/loadavg)" | sort -g | awk '{v[NR] = $1} END {printf "%.1f-%.1f", v[1], v[NR]}')
  commit=$(git -C "$root" describe --always --dirty 2>/dev/null || echo "?")
  { echo "# $tsvName: $(date -u '+%Y-%m-%d %H:%M') UTC, load average $load, $commit, RUNS=$runs"; cat "$tsv"; } > "$data/$tsvName.tsv"
  rm -f "$tsv"
}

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
  local figures
  figures=$(printf "%s %s %.2f %.0f %.3f %s" "$1" "$2" "$wall" "$(echo "$mem / 1024" | bc -l)" "$floor" "$iters")
  # shellcheck disable=SC2086
  printf "| %s | %s | %s s | %s MB | %s s | %s |\n" $figures
  # shellcheck disable=SC2086
  tsvRow $figures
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
  local ratio mem
  ratio=$(printf "%.2f" "$(echo "$sweep / $read" | bc -l)")
  mem=$(printf "%.0f" "$(echo "$(cat "$dir/digitize-rss.txt") / 1024" | bc -l)")
  printf "| %s | %s ms | %s ms | %s | %s | %s MB |\n" "$1" "$read" "$sweep" "$ratio" "${points:-?}" "$mem"
  # The points as a number: Google Benchmark's 10.01k is 10010.
  tsvRow "$1" "$read" "$sweep" "$ratio" "$(echo "${points:-?}" | awk '{n = $1 + 0; if (/k$/) n *= 1e3; if (/M$/) n *= 1e6; print (/^[0-9]/) ? sprintf("%.0f", n) : "?"}')" "$mem"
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
  local jobs line figures=("$1")
  line="| $1 |"
  for jobs in 1 2; do
    local walls="" rss=""
    for _ in $(seq "$runs"); do
      /usr/bin/time -f "%e %M" -o "$dir/study-time.txt" "$pivotal" run "$config" --jobs "$jobs" --force -q \
        > /dev/null 2> "$dir/study-stderr.txt" || { cat "$dir/study-stderr.txt" >&2; exit 1; }
      walls+="$(cut -d' ' -f1 "$dir/study-time.txt") "
      rss+="$(cut -d' ' -f2 "$dir/study-time.txt") "
    done
    figures+=("$(echo "$walls" | tr ' ' '\n' | median)" "$(echo "$(echo "$rss" | tr ' ' '\n' | median) / 1024" | bc)")
    line+=" ${figures[-2]} s | ${figures[-1]} MB |"
  done
  echo "$line"
  tsvRow "${figures[@]}"
}

echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
if [ "$what" = study ] || [ "$what" = all ]; then
  echo "| subjects | --jobs 1 (median of $runs) | peak RSS | --jobs 2 | peak RSS |"
  echo "|---:|---:|---:|---:|---:|"
  beginTsv study subjects jobs1_s jobs1_rss_mb jobs2_s jobs2_rss_mb
  for n in $subjects; do studyRow "$n"; done
  endTsv
fi
if [ "$what" = digitize ] || [ "$what" = all ]; then
  echo "| frames | reading the poses (CPU) | sweep digitizing (CPU) | ratio | points kept | peak RSS (the bench process) |"
  echo "|---:|---:|---:|---:|---:|---:|"
  beginTsv digitize frames read_ms digitize_ms ratio points rss_mb
  for n in $frames; do digitizeRow "$n"; done
  endTsv
fi
if [ "$what" = sweep ] || [ "$what" = all ]; then
  header
  beginTsv sweep triangles points wall_s rss_mb cat_s icp_steps
  for n in $sweeps; do row 1000000 "$n"; done
  endTsv
fi
if [ "$what" = mesh ] || [ "$what" = all ]; then
  header
  beginTsv mesh triangles points wall_s rss_mb cat_s icp_steps
  for t in $meshes; do row "$t" 20000; done
  endTsv
fi
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
