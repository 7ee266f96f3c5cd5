#!/usr/bin/env bash
# ThreadSanitizer over pivotal's own threads: one clang-14 tree (build-tsan,
# -O1 -gline-tables-only) with only the test binaries that exercise them: the
# parallel pivot accumulation (test_cal, PivotLsq.*), the record flusher and
# `pivotal record` (test_record), and the live OpenIGTLink client against the
# threaded test server, live calibration and live digitizing (test_igtl), and
# the page server of --serve with its Beast clients (test_serve), and
# the batch runner's subjects in parallel on oneTBB (`pivotal run --jobs 2`,
# run by test_run as a child process that inherits TSAN_OPTIONS: a race
# there ends it with TSan's exit code and fails the test), and the readers'
# parallel parse of large files (test_io, ParallelRead.*: small files cut
# into pieces of a few bytes).
# Uninstrumented libraries are suppressed in scripts/tsan.supp.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${PIVOTAL_TSAN_BUILD_DIR:-$root/build-tsan}"
bash "$root/scripts/clang-tree.sh" "$build" -DPIVOTAL_TSAN=ON -DPIVOTAL_BUILD_FUZZERS=OFF
# Set before building: gtest's test discovery runs the binaries at build time.
export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$root/scripts/tsan.supp"
ninja -C "$build" -j "${PIVOTAL_JOBS:-2}" test_cal test_io test_record test_igtl test_serve test_run pivotal
export PIVOTAL_TEST_SCALE="${PIVOTAL_TEST_SCALE:-0.25}"
status=0
run() {  # binary [gtest filter]
  local started
  started="$(date +%s)"
  if ! "$build/tests/$1" --gtest_filter="${2:-*}" > "$build/tsan_$1.log" 2>&1; then
    echo "TSAN FAILURE in $1:"; tail -80 "$build/tsan_$1.log"; status=1
  fi
  echo "== $1 ${2:-}: $(grep -c '^\[       OK' "$build/tsan_$1.log" || true) tests, $(( $(date +%s) - started )) s"
}
run test_cal 'PivotLsq.*'
run test_io 'ParallelRead.*'
run test_record
# Less the guided sweep: its pivotal builds a mesh index with oneTBB on the
# main thread, and TSan sees the task bodies handed to TBB's workers without
# the synchronisation inside libtbb (not instrumented), so it reports races
# in parallel_for's own copies that cannot be suppressed without hiding the
# bodies too. The guide's threads stay checked by the landmark guidance tests.
run test_igtl '*-LiveGuidance.SweepFollowsTheMeshAndStopsAtItsTreGoal'
run test_serve
run test_run 'BatchRun.TwoJobsGiveTheSameNumbersAsOne:BatchRun.AFailingSubjectDoesNotStopTheOthers'
exit $status
