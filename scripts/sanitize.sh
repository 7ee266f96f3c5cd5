#!/usr/bin/env bash
# One clang tree with AddressSanitizer + UndefinedBehaviorSanitizer
# (-O1 -gline-tables-only) that builds the tests and the fuzzers, not the
# benchmarks. Runs the whole test suite in it (heavy statistical tests at
# reduced scale, same assertions), then replays the fuzz corpora.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${PIVOTAL_ASAN_BUILD_DIR:-$root/build-asan}"
bash "$root/scripts/clang-tree.sh" "$build" -DPIVOTAL_ASAN=ON -DPIVOTAL_BUILD_FUZZERS=ON
ninja -C "$build" -j "${PIVOTAL_JOBS:-2}"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:halt_on_error=1"
# One leak of libOpenIGTLink's own, in the tests' client only (the file says which and why).
export LSAN_OPTIONS="suppressions=$root/scripts/lsan-suppressions.txt"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export PIVOTAL_TEST_SCALE="${PIVOTAL_TEST_SCALE:-0.25}"
(cd "$build" && ctest --output-on-failure -j "${PIVOTAL_JOBS:-2}" --timeout 1800)
PIVOTAL_FUZZ_BUILD_DIR="$build" bash "$root/scripts/fuzz.sh"
