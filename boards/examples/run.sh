#!/usr/bin/env bash
# The main job until the cell simulation lands: builds (release) and runs
# example 01, the closed loop around a point obstacle, and keeps its output.
set -euo pipefail
cd "$(dirname "$0")/../.."
source tests/deps.sh
sidestep_install_deps

cmake --preset host-release >/dev/null
cmake --build --preset host-release --target 01_point_obstacle -j "$(nproc)" >/dev/null
out=build/results/01_point_obstacle.txt
mkdir -p "$(dirname "$out")"
status=0
build/host-release/boards/examples/01_point_obstacle | tee "$out" || status=$?
echo "sidestep: result written to $out"
exit "$status"
