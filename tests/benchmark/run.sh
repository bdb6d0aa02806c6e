#!/usr/bin/env bash
# The benchmark entry point: builds the "bench" preset, runs Google Benchmark
# (10 repetitions, sidestep and the FCL / KDL references in one binary), then
# counts the instructions of one control cycle under valgrind callgrind for
# the easiest and the hardest inputs, and of the set minimum and every
# distance (scalar and batch) for 1000 obstacles. Writes
# build/results/benchmark.json and build/results/benchmark.md, and prints
# the table.
# Usage: bash tests/benchmark/run.sh [--quick]
set -euo pipefail
cd "$(dirname "$0")/../.."
source tests/deps.sh
sidestep_install_deps

reps=10
min_time=0.5
if [ "${1:-}" = "--quick" ]; then reps=3; min_time=0.1; fi
cmake --preset bench >/dev/null
cmake --build --preset bench -j "$(nproc)" --target bench_core cycle_once distance_once >/dev/null
out=build/results
mkdir -p "$out"
echo "=== Google Benchmark (${reps} repetitions)"
build/bench/tests/benchmark/bench_core --benchmark_repetitions="$reps" \
  --benchmark_min_time="$min_time" --benchmark_out="$out/benchmark-raw.json" \
  --benchmark_out_format=json >/dev/null
echo "=== callgrind: one control cycle per scene"
: >"$out/callgrind.txt"
for repulsion in all_pairs closest_pair; do
  for scene in all_far near_human many_within_d0 degenerate_parallel people1 people3 people6; do
    valgrind --tool=callgrind --instr-atstart=no --callgrind-out-file="$out/callgrind.$scene.$repulsion" \
      build/bench/tests/benchmark/cycle_once "$scene" 32 "$repulsion" >/dev/null 2>&1
    ir=$(grep -E '^totals:' "$out/callgrind.$scene.$repulsion" | awk '{print $2}')
    echo "$scene/$repulsion $ir" >>"$out/callgrind.txt"
  done
done
echo "=== callgrind: the set minimum and every distance, scalar and batch"
for scene in near_human many_within_d0; do
  for routine in min_scalar min_batch all_scalar all_batch; do
    cg="$out/callgrind.distance.$routine.$scene"
    valgrind --tool=callgrind --instr-atstart=no --callgrind-out-file="$cg" \
      build/bench/tests/benchmark/distance_once "$routine" "$scene" 1000 >/dev/null 2>&1
    echo "distance/$routine/$scene/1000 $(grep -E '^totals:' "$cg" | awk '{print $2}')" >>"$out/callgrind.txt"
  done
done
python3 tests/benchmark/report.py "$out/benchmark-raw.json" "$out/callgrind.txt" \
  "$out/benchmark.json" "$out/benchmark.md"
cat "$out/benchmark.md"
echo "sidestep: results in $out/benchmark.json and $out/benchmark.md"
