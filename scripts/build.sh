#!/usr/bin/env bash
# Configures and builds pivotal with Ninja in build/ (Release unless
# BUILD_TYPE says otherwise). Extra arguments go to CMake.
# Usage: scripts/build.sh [cmake args...] [-- ninja targets...]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${PIVOTAL_BUILD_DIR:-$root/build}"
cmake_args=()
targets=()
while [ "$#" -gt 0 ]; do
  if [ "$1" = "--" ]; then shift; targets=("$@"); break; fi
  cmake_args+=("$1"); shift
done
launcher=()
if command -v ccache >/dev/null 2>&1; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE="${BUILD_TYPE:-Release}" "${launcher[@]}" "${cmake_args[@]}" >/dev/null
ninja -C "$build" -j "${PIVOTAL_JOBS:-2}" "${targets[@]}"
