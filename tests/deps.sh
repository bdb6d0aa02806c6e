#!/usr/bin/env bash
# The one list of Debian 12 packages sidestep builds and tests with.
# Sourced by tests/run.sh and boards/examples/run.sh; installs what is missing
# (as root, or through sudo), and does nothing when everything is there.
set -euo pipefail

SIDESTEP_DEBS=(
  cmake ninja-build g++ pkg-config   # build
  libeigen3-dev                      # core (header only)
  libgtest-dev libgmock-dev          # tests
  libfcl-dev liborocos-kdl-dev       # test oracles only: capsule distance, kinematics
  clang-14 libclang-rt-14-dev        # fuzz targets (libFuzzer)
  clang-format-14 clang-tidy-14      # format and static checks of changed files (tests/lint.sh)
  g++-aarch64-linux-gnu qemu-user    # ARM64 cross build, its tests under qemu-user
  libcli11-dev nlohmann-json3-dev    # tools: command lines, JSON results
  libyaml-cpp-dev python3-matplotlib # the cell simulation: scenario files, plots
  rt-tests                           # cyclictest, the timing baseline
  libbenchmark-dev valgrind python3  # benchmarks and instruction counts
)

sidestep_install_deps() {
  local missing=()
  for p in "${SIDESTEP_DEBS[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ((${#missing[@]} == 0)); then
    return 0
  fi
  echo "sidestep: installing Debian packages: ${missing[*]}"
  local sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
}
