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
cmake --preset fuzz >/dev/null
# Every target fuzz/CMakeLists.txt declares (sidestep_fuzz writes the list).
mapfile -t targets < build/fuzz/fuzz_targets.txt
# Only the fuzz targets (the preset would also build the boards).
cmake --build --preset fuzz -j "$(nproc)" --target "${targets[@]/#/fuzz_}"
# One target per core at a time (each fuzzer is single-threaded), so the
# run takes SECONDS x targets / cores; SIDESTEP_FUZZ_JOBS sets another
# number of targets at a time (the test command's smoke run takes four
# more than the cores, so eighteen targets take three rounds on two cores:
# 30 s at 10 s each, with fewer executions per target than one per core).
run_one() {
  local target=$1
  local work=build/fuzz-corpus/${target}
  mkdir -p "$work"
  local log=build/fuzz/${target}.log
  build/fuzz/fuzz/fuzz_${target} -max_total_time="${seconds}" -print_final_stats=1 \
    -artifact_prefix=build/fuzz/${target}- \
    "$work" "fuzz/corpus/${target}" >"$log" 2>&1
}
jobs=${SIDESTEP_FUZZ_JOBS:-$(nproc)}
failed=0
for ((i = 0; i < ${#targets[@]}; i += jobs)); do
  batch=("${targets[@]:i:jobs}")
  echo "=== fuzz ${batch[*]}: ${seconds} s each"
  pids=()
  for target in "${batch[@]}"; do
    run_one "$target" &
    pids+=($!)
  done
  for k in "${!batch[@]}"; do
    target=${batch[$k]}
    log=build/fuzz/${target}.log
    if ! wait "${pids[$k]}"; then
      tail -40 "$log"
      echo "fuzz ${target}: FAILED"
      failed=1
      continue
    fi
    execs=$(grep -E '^stat::number_of_executed_units' "$log" | awk '{print $2}')
    echo "fuzz ${target}: ${execs} executions, 0 findings"
  done
done
exit ${failed}
