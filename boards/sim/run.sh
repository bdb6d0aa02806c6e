#!/usr/bin/env bash
# The main job: builds the cell simulation (release) and runs the paper's
# configuration 3, the door card, at 25 Hz. Results and plots go to
# build/results/config3/. Extra arguments go to sidestep-sim, e.g.
#   bash boards/sim/run.sh --scenario config1-y --out build/results/config1-y
#   bash boards/sim/run.sh --runs 1000 --out build/results/campaign
set -euo pipefail
cd "$(dirname "$0")/../.."
source tests/deps.sh
sidestep_install_deps sim  # only the main job's packages

cmake --preset host-release >/dev/null
cmake --build --preset host-release --target sidestep-sim -j "$(nproc)" >/dev/null
args=("$@")
if [ ${#args[@]} -eq 0 ]; then args=(--scenario config3 --out build/results/config3); fi
exec build/host-release/boards/sim/sidestep-sim "${args[@]}"
