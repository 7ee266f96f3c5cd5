#!/usr/bin/env bash
# Installs the Debian 12 packages pivotal builds with, only those missing.
# Idempotent: a second run installs nothing.
set -euo pipefail

packages=(
  build-essential cmake ninja-build git
  libeigen3-dev libboost-dev nlohmann-json3-dev libcli11-dev libpugixml-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libpcl-dev
  libopenigtlink-dev
  libembree-dev libtbb-dev libssl-dev
  libjs-three
)
# libjs-three: three.js, built into the page of --serve (apps/CMakeLists.txt).
# The HTML report's and the --serve page's browser tests (headless Chromium; node
# and npm install the pinned puppeteer-core of tests/browser/), the CloudCompare check of the PLY
# fields (under xvfb-run), the study run on a single-node Slurm (scripts/slurm-test.sh), the
# Python module (pybind11, NumPy) and its pytest suite, and CPack's Debian package
# (dpkg-shlibdeps from dpkg-dev, file). The demo needs none of them.
if [ "${PIVOTAL_NO_TEST_PACKAGES:-}" != "1" ]; then
  packages+=(chromium cloudcompare xvfb xauth slurm-wlm munge)
  packages+=(pybind11-dev python3-dev python3-numpy python3-pytest dpkg-dev file)
  # Debian's nodejs and npm, unless node and npm are there already: a nodejs
  # from elsewhere carries its own npm and conflicts with Debian's.
  if ! command -v node >/dev/null 2>&1; then packages+=(nodejs); fi
  if ! command -v npm >/dev/null 2>&1; then packages+=(npm); fi
fi
if [ "${PIVOTAL_EXTRA_PACKAGES:-}" != "" ]; then
  # shellcheck disable=SC2206
  packages+=(${PIVOTAL_EXTRA_PACKAGES})
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ "${#missing[@]}" -gt 0 ]; then
  echo "pivotal: installing ${missing[*]}"
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  $sudo apt-get update -q
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
