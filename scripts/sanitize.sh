#!/usr/bin/env bash
# One clang tree with AddressSanitizer + UndefinedBehaviorSanitizer
# (-O1 -gline-tables-only) that builds the tests and the fuzzers, not the
# benchmarks. Runs the whole test suite in it (heavy statistical tests at
# reduced scale, same assertions), then replays the fuzz corpora.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
PIVOTAL_EXTRA_PACKAGES="clang-14 libclang-rt-14-dev ${PIVOTAL_EXTRA_PACKAGES:-}" bash "$root/scripts/install-deps.sh"
build="${PIVOTAL_ASAN_BUILD_DIR:-$root/build-asan}"
launcher=()
if command -v ccache >/dev/null 2>&1; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
CC=clang-14 CXX=clang++-14 cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" \
  -DPIVOTAL_ASAN=ON -DPIVOTAL_BUILD_FUZZERS=ON -DPIVOTAL_BUILD_TESTS=ON -DPIVOTAL_BUILD_BENCH=OFF \
  "${launcher[@]}" >/dev/null
ninja -C "$build" -j "${PIVOTAL_JOBS:-2}"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:halt_on_error=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export PIVOTAL_TEST_SCALE="${PIVOTAL_TEST_SCALE:-0.25}"
(cd "$build" && ctest --output-on-failure -j "${PIVOTAL_JOBS:-2}" --timeout 1800)
PIVOTAL_FUZZ_BUILD_DIR="$build" bash "$root/scripts/fuzz.sh"
