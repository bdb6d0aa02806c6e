#!/usr/bin/env bash
# The test suite: installs the Debian packages it needs, then configures,
# builds and runs ctest for the host presets (debug with ASan + UBSan, and
# release, which also boots a qemu VM to run the SocketCAN tests on a real
# kernel CAN stack) and both industrial-PC presets (x86_64-ipc natively, aarch64 under
# qemu-user), checks the format and runs clang-tidy on the C++ files changed
# since the style was adopted (tests/lint.sh), then runs each fuzz target
# for 10 s, six at a time (SIDESTEP_FUZZ_SECONDS, SIDESTEP_FUZZ_JOBS; the
# long runs are `bash fuzz/run.sh 3600`).
# Exit status is non-zero if anything fails.
set -euo pipefail
cd "$(dirname "$0")/.."
source tests/deps.sh
sidestep_install_deps
sidestep_arm64_overlay
sidestep_vm_kernel

jobs=$(nproc)
# Each stage's heading carries the seconds since the start: the budget is
# 30 minutes on a fresh machine, and this is where its time goes.
stage() { echo "=== [${SECONDS} s] $*"; }
# host-debug: ASan + UBSan. host-release: -O3. x86_64-ipc: x86-64-v2 with
# static libstdc++. aarch64: cross-built, tests under qemu-user.
for preset in host-debug host-release x86_64-ipc aarch64; do
  stage "${preset}: configure and build"
  # What each preset adds or leaves out, to stay within the CI budget:
  # - host-debug (ASan + UBSan): the device tests, the tools and the
  #   simulation (short campaigns; the core runs under the sanitizers
  #   through it, besides the core's fuzz targets);
  # - host-release: the simulation with its acceptance campaigns, the
  #   cell's end-to-end runs, hal's real-time tests (with ThreadSanitizer)
  #   and the SocketCAN tests in a qemu VM (tests/vm/); not the core's unit
  #   tests nor the no-heap check (both shipped builds run them), nor the
  #   other device tests, nor the tools (but the IMU tool's object, which
  #   the VM runs);
  # - x86_64-ipc, the shipped build: the core's unit tests and oracles, the
  #   closed loop, the no-heap check, the board loader, the person sources
  #   and the numbered examples (built only there), not the simulation;
  # - aarch64 (cross-built, under qemu-user): the core's unit tests, the
  #   board loader, the cell and its package, and the no-heap check (in double).
  extra=()
  targets=()
  case "${preset}" in
    # host-debug without debug info (a quarter less compile time; the
    # sanitizers' reports still name the functions, UBSan's the lines) and
    # at -Og (a third less), but the core and the simulation at -O1
    # (sidestep_sanitize_optimised: their speed is the ctest's).
    # The end-to-end runs of sidestep-cell (cell.e2e.*, real time, a minute)
    # run once, in host-release. The cell's explicit instantiations, a
    # compile check that nothing links (a minute of compile CPU per
    # preset), are compiled once, by host-release. The core's float
    # configuration (a minute of compile under ASan for one closed-loop
    # test) is the shipped builds'.
    host-debug) extra=(-DSIDESTEP_BUILD_EXAMPLES=OFF -DSIDESTEP_UNIT_TESTS=OFF -DSIDESTEP_CELL_E2E=OFF
      -DSIDESTEP_CORE_CELL_CHECK=OFF -DSIDESTEP_CORE_FLOAT=OFF "-DCMAKE_CXX_FLAGS_DEBUG=-g0 -Og") ;;
    host-release)
      extra=(-DSIDESTEP_VM_TESTS=ON -DSIDESTEP_BUILD_EXAMPLES=OFF -DSIDESTEP_DEVICE_TESTS=OFF
        -DSIDESTEP_BUILD_TOOLS=OFF -DSIDESTEP_NO_HEAP_TEST=OFF -DSIDESTEP_UNIT_TESTS=OFF -DSIDESTEP_HAL_RT_TESTS=ON)
      ;;
    # x86_64-ipc builds what its tests run, and the tools its Debian
    # package ships (cell.package).
    x86_64-ipc)
      extra=(-DSIDESTEP_DEVICE_TESTS=OFF -DSIDESTEP_BUILD_SIM=OFF -DSIDESTEP_CORE_CELL_CHECK=OFF)
      targets=(--target test_no_heap sidestep-cell sidestep-robot sidestep-scan sidestep-imu sidestep-rt-timing test_board test_devices test_cli test_person_sources test_closed_loop 01_point_obstacle
        02_closest_pair 03_custom_robot 04_cell_1khz test_capsule_distance test_kinematics test_geometry_cases
        test_batch_distance test_control_law test_cell test_safety_io test_repulsion_shaping test_supervisor test_supervisor_gate test_fixtures test_path_human
        test_body_estimate test_hal_rt test_legs)
      ;;
    # aarch64: the device tests run natively in host-debug (ASan + UBSan)
    # and are fuzzed; here they would cost a minute and a half of the budget.
    # The no-heap check in double (the cell's core; x86_64-ipc checks both).
    aarch64) extra=(-DSIDESTEP_BUILD_EXAMPLES=OFF -DSIDESTEP_DEVICE_TESTS=OFF -DSIDESTEP_CORE_CELL_CHECK=OFF
      -DSIDESTEP_NO_HEAP_FLOAT=OFF) ;;
  esac
  cmake --preset "${preset}" "${extra[@]}" >/dev/null
  cmake --build --preset "${preset}" -j "${jobs}" "${targets[@]}"
  stage "${preset}: ctest"
  ctest --preset "${preset}" -j "${jobs}"
  if [ "${preset}" = host-release ]; then
    stage "format and static checks of the changed files"
    bash tests/lint.sh
    # The benchmarks are not built per commit (73 s of the budget): the
    # long-run command tests/benchmark/run.sh builds and runs them.
  fi
done

stage "fuzz smoke run (${SIDESTEP_FUZZ_SECONDS:-10} s per target)"
SIDESTEP_FUZZ_JOBS=${SIDESTEP_FUZZ_JOBS:-$(($(nproc) + 4))} bash fuzz/run.sh "${SIDESTEP_FUZZ_SECONDS:-10}"
echo "sidestep: all test presets and fuzz smoke runs passed (${SECONDS} s)"
