#!/usr/bin/env bash
# The one list of Debian 12 packages sidestep builds and tests with.
# Sourced by the run scripts (boards/sim/run.sh asks for the main job's part only); installs what is missing
# (as root, or through sudo), and does nothing when everything is there.
set -euo pipefail

# The main job (boards/sim/run.sh: the simulation built in host-release and
# run, its plots and its replay page) needs only these.
SIDESTEP_SIM_DEBS=(
  cmake ninja-build g++ pkg-config   # build
  ccache                             # ... the compiler cache (cmake/SidestepCcache.cmake)
  libeigen3-dev                      # core (header only)
  libgtest-dev libgmock-dev          # the host-release configure also sets up the tests
  libcli11-dev nlohmann-json3-dev    # command lines, JSON results
  libyaml-cpp-dev python3-matplotlib # the cell simulation: scenario and board files, plots
  nanopb libnanopb-dev zlib1g-dev    # FRI: protobuf schema compiler and runtime, 2.7's CRC-32
  libjs-three                        # the replay page (three.js, inlined into replay.html)
)
# Everything else the test command and the long runs use.
SIDESTEP_DEBS=(
  "${SIDESTEP_SIM_DEBS[@]}"
  libfcl-dev liborocos-kdl-dev       # test oracles only: capsule distance, kinematics
  clang-14 libclang-rt-14-dev        # fuzz targets (libFuzzer)
  clang-format-14 clang-tidy-14      # format and static checks of changed files (tests/lint.sh)
  g++-aarch64-linux-gnu qemu-user    # ARM64 cross build, its tests under qemu-user
  protobuf-compiler python3-protobuf # FRI: the independent protobuf cross-check (test only)
  rt-tests                           # cyclictest, the timing baseline
  libbenchmark-dev valgrind python3  # benchmarks and instruction counts
  qemu-system-x86 busybox-static     # the SocketCAN tests in a VM with a real kernel CAN stack
  can-utils cpio iproute2            # ... cansend / candump as its peer, the initramfs, ip link add type vcan
  chromium chromium-driver           # the replay page tested in a real browser, headless
  python3-selenium python3-pil       # ... driven through selenium; screenshots' pixels
)

# sidestep_install_deps [sim]: the whole list, or with `sim` the main job's.
sidestep_install_deps() {
  local missing=() wanted=("${SIDESTEP_DEBS[@]}")
  if [ "${1:-}" = sim ]; then wanted=("${SIDESTEP_SIM_DEBS[@]}"); fi
  for p in "${wanted[@]}"; do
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

# The ARM64 build's target libraries that Debian's cross toolchain lacks
# (yaml-cpp for the board loader; nanopb and zlib for the FRI client; all
# linked statically; GoogleTest's static libraries for the tests, which
# would otherwise be compiled from /usr/src/googletest). Debian ships
# them as arm64 packages; libyaml-cpp-dev is not co-installable across
# architectures, so its arm64 package is unpacked into a local overlay
# (build/deps/aarch64-linux-gnu) that toolchains/aarch64-linux-gnu.cmake adds
# to its find roots. Needs the arm64 package lists (dpkg --add-architecture
# arm64; nothing arm64 is installed into the system). Does nothing when the
# overlay is there.
SIDESTEP_ARM64_OVERLAY_DEBS=(libyaml-cpp-dev libnanopb-dev zlib1g-dev libgtest-dev)

sidestep_arm64_overlay() {
  local root
  root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/build/deps/aarch64-linux-gnu"
  # The marker names the packages unpacked: a longer list unpacks again.
  if [ -f "${root}/.complete" ] && [ "$(cat "${root}/.complete")" = "${SIDESTEP_ARM64_OVERLAY_DEBS[*]}" ]; then
    return 0
  fi
  echo "sidestep: unpacking the arm64 target libraries into ${root}: ${SIDESTEP_ARM64_OVERLAY_DEBS[*]}"
  local sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  if ! dpkg --print-foreign-architectures | grep -qx arm64; then
    $sudo dpkg --add-architecture arm64
    $sudo apt-get update -qq
  fi
  local tmp
  tmp="$(mktemp -d)"
  chmod 0755 "${tmp}"  # apt's download user writes here
  local debs=()
  for p in "${SIDESTEP_ARM64_OVERLAY_DEBS[@]}"; do debs+=("${p}:arm64"); done
  if ! (cd "${tmp}" && apt-get download -qq "${debs[@]}" 2>/dev/null); then
    $sudo apt-get update -qq
    (cd "${tmp}" && apt-get download -qq "${debs[@]}")
  fi
  rm -rf "${root}"
  mkdir -p "${root}"
  for deb in "${tmp}"/*.deb; do dpkg-deb -x "${deb}" "${root}"; done
  rm -rf "${tmp}"
  echo "${SIDESTEP_ARM64_OVERLAY_DEBS[*]}" > "${root}/.complete"
}

# Debian's kernel for the SocketCAN VM test (tests/vm/socketcan_vm.sh):
# linux-image-amd64's current image package, downloaded and unpacked into
# build/deps/vm-kernel (vmlinuz and its CAN modules). Does nothing when it
# is there.
sidestep_vm_kernel() {
  local root
  root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/build/deps/vm-kernel"
  if [ -f "${root}/.complete" ]; then
    return 0
  fi
  local pkg
  pkg="$(apt-cache depends linux-image-amd64 2>/dev/null | sed -n 's/^ *Depends: \(linux-image-[0-9].*\)$/\1/p' | head -n 1)"
  if [ -z "${pkg}" ]; then
    local sudo=""
    if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
    $sudo apt-get update -qq
    pkg="$(apt-cache depends linux-image-amd64 | sed -n 's/^ *Depends: \(linux-image-[0-9].*\)$/\1/p' | head -n 1)"
  fi
  echo "sidestep: unpacking ${pkg} (the SocketCAN VM test's kernel) into ${root}"
  local tmp
  tmp="$(mktemp -d)"
  chmod 0755 "${tmp}"
  (cd "${tmp}" && apt-get download -qq -o APT::Sandbox::User=root "${pkg}")
  rm -rf "${root}"
  mkdir -p "${root}"
  dpkg-deb -x "${tmp}"/*.deb "${tmp}/x"
  cp "${tmp}"/x/boot/vmlinuz-* "${root}/vmlinuz"
  local m
  for m in net/can/can.ko net/can/can-raw.ko drivers/net/can/dev/can-dev.ko drivers/net/can/vcan.ko; do
    cp "$(ls "${tmp}"/x/lib/modules/*/kernel/"${m}"* | head -n 1)" "${root}/"
  done
  echo "${pkg}" > "${root}/.complete"
  rm -rf "${tmp}"
}
