#!/usr/bin/env bash
# Installs what is missing, builds everything with warnings as errors, and
# runs the whole test suite through CTest.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/install-deps.sh"
bash "$root/scripts/build.sh" -DPIVOTAL_BUILD_TESTS=ON -DPIVOTAL_WERROR=ON
cd "${PIVOTAL_BUILD_DIR:-$root/build}"
ctest --output-on-failure -j "${PIVOTAL_JOBS:-2}" --timeout 900
