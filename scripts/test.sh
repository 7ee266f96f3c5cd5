#!/usr/bin/env bash
# Installs what is missing, checks the formatting (clang-format-14) and the
# layering of includes (part of the build), builds everything with warnings
# as errors, and runs the whole test suite through CTest; then the same suite under
# AddressSanitizer + UBSan and the fuzz targets (scripts/sanitize.sh), then
# ThreadSanitizer over pivotal's own threads (scripts/tsan.sh). Between the two,
# scripts/package-test.sh installs the build and checks the CMake package and the .deb.
# PIVOTAL_SKIP_SANITIZE=1 stops after the first pass.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/install-deps.sh"
bash "$root/scripts/check-format.sh"
bash "$root/scripts/build.sh" -DPIVOTAL_BUILD_TESTS=ON -DPIVOTAL_WERROR=ON
(cd "${PIVOTAL_BUILD_DIR:-$root/build}" && ctest --output-on-failure -j "${PIVOTAL_JOBS:-2}" --timeout 900)
# One line for CI logs: the size of the bad-input catalogue (tests/test_bad_input.cpp).
echo "bad-input catalogue: $("${PIVOTAL_BUILD_DIR:-$root/build}/tests/test_bad_input" --gtest_list_tests \
  --gtest_filter='Rows/BadInputCatalogue.*' | grep -c '^  ') rows"
# The installed CMake package with a project built on it, and the Debian package.
bash "$root/scripts/package-test.sh" "${PIVOTAL_BUILD_DIR:-$root/build}"
if [ "${PIVOTAL_SKIP_SANITIZE:-0}" != "1" ]; then
  bash "$root/scripts/sanitize.sh"
  bash "$root/scripts/tsan.sh"
fi
