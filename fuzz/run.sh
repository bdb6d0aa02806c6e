#!/usr/bin/env bash
# Builds the fuzz targets (clang-14, libFuzzer, ASan + UBSan) and runs each
# for SECONDS seconds (default 60) from its seed corpus in fuzz/corpus/.
# New inputs go to build/fuzz-corpus/<target>, so the committed seeds stay
# as they are. Prints the executions each target achieved.
# Usage: bash fuzz/run.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
source tests/deps.sh
sidestep_install_deps
targets=(capsule_distance control_step cola_a_deframer cola_b_deframer lmdscandata fri_monitoring kst_reply)
cmake --preset fuzz >/dev/null
# Only the fuzz targets (the preset would also build the boards).
cmake --build --preset fuzz -j "$(nproc)" --target "${targets[@]/#/fuzz_}"
for target in "${targets[@]}"; do
  work=build/fuzz-corpus/${target}
  mkdir -p "$work"
  log=build/fuzz/${target}.log
  echo "=== fuzz ${target}: ${seconds} s"
  build/fuzz/fuzz/fuzz_${target} -max_total_time="${seconds}" -print_final_stats=1 \
    -artifact_prefix=build/fuzz/${target}- \
    "$work" "fuzz/corpus/${target}" >"$log" 2>&1 || { tail -40 "$log"; echo "fuzz ${target}: FAILED"; exit 1; }
  execs=$(grep -E '^stat::number_of_executed_units' "$log" | awk '{print $2}')
  echo "fuzz ${target}: ${execs} executions, 0 findings"
done
