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
)
# The HTML report's browser test (headless Chromium), the CloudCompare check of the PLY
# fields (under xvfb-run), the study run on a single-node Slurm (scripts/slurm-test.sh), the
# Python module (pybind11, NumPy) and its pytest suite, and CPack's Debian package
# (dpkg-shlibdeps from dpkg-dev, file). The demo needs none of them.
if [ "${PIVOTAL_NO_TEST_PACKAGES:-}" != "1" ]; then
  packages+=(chromium cloudcompare xvfb xauth slurm-wlm munge)
  packages+=(pybind11-dev python3-dev python3-numpy python3-pytest dpkg-dev file)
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
