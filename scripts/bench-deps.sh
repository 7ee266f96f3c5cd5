#!/usr/bin/env bash
# Installs what the benchmarks compare against beyond the build's packages:
# Debian's libopen3d-dev (Open3D 0.16) for bench_register's Open3D rows.
# For benchmarking only: the program never links Open3D, and CI does not run
# this script (bench/CMakeLists.txt compares Open3D only when CMake finds it).
set -euo pipefail
PIVOTAL_EXTRA_PACKAGES="libopen3d-dev ${PIVOTAL_EXTRA_PACKAGES:-}" \
  exec bash "$(dirname "$0")/install-deps.sh"
