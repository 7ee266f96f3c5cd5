#!/usr/bin/env bash
# Configures a clang-14 sanitizer tree (-O1 -gline-tables-only, no benchmarks)
# for scripts/sanitize.sh and scripts/tsan.sh, installing clang if missing.
# Usage: scripts/clang-tree.sh BUILD_DIR [cmake args...]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="$1"
shift
PIVOTAL_EXTRA_PACKAGES="clang-14 libclang-rt-14-dev ${PIVOTAL_EXTRA_PACKAGES:-}" bash "$root/scripts/install-deps.sh"
launcher=()
if command -v ccache >/dev/null 2>&1; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
CC=clang-14 CXX=clang++-14 cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" \
  -DPIVOTAL_BUILD_TESTS=ON -DPIVOTAL_BUILD_BENCH=OFF -DPIVOTAL_BUILD_PYTHON=OFF "${launcher[@]}" "$@" >/dev/null
