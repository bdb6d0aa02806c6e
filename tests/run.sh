#!/usr/bin/env bash
# The test suite: installs the Debian packages it needs, then configures,
# builds and runs ctest for both host presets (debug with ASan + UBSan, and
# release). Exit status is non-zero if anything fails.
set -euo pipefail
cd "$(dirname "$0")/.."
source tests/deps.sh
sidestep_install_deps

jobs=$(nproc)
for preset in host-debug host-release; do
  echo "=== ${preset}: configure and build"
  cmake --preset "${preset}" >/dev/null
  cmake --build --preset "${preset}" -j "${jobs}"
  echo "=== ${preset}: ctest"
  ctest --preset "${preset}" -j "${jobs}"
done
echo "sidestep: all test presets passed"
