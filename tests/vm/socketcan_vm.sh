#!/usr/bin/env bash
# The SocketCAN tests on a real kernel CAN stack: boots Debian's kernel
# (build/deps/vm-kernel, from tests/deps.sh's sidestep_vm_kernel) in qemu
# with an initramfs holding busybox, the kernel's can, can-raw, can-dev and
# vcan modules, iproute2's ip (busybox's cannot add a vcan link), can-utils'
# cansend and candump with the libraries they need, and the static test
# binary. The VM's init loads the modules, adds vcan0 (CAN FD MTU), runs the
# tests and powers off. qemu's exit code is always 0, so the verdict is read
# from the console: the test binary's exit status and GoogleTest's counts,
# with no test skipped.
#
# usage: socketcan_vm.sh TEST_BINARY KERNEL_DIR WORK_DIR [IMU_TOOL]
# IMU_TOOL: a static sidestep-imu, put on the VM's PATH for the tool's test.
set -euo pipefail
test_binary=$1
kernel_dir=$2
work=$3
imu_tool=${4:-}

source "$(dirname "$0")/vm_common.sh"
vm_require "${kernel_dir}" cansend candump ip

rm -rf "${work}"
root="${work}/root"
vm_root "${root}" "${kernel_dir}"
cp "${test_binary}" "${root}/bin/test_socketcan"
if [ -n "${imu_tool}" ]; then cp "${imu_tool}" "${root}/bin/sidestep-imu"; fi
# Dynamically linked peers: the binaries and every library ldd names.
for tool in ip cansend candump; do vm_copy "${root}" "$(command -v "${tool}")" "/sbin/${tool}"; done

cat > "${root}/init" <<'INIT'
#!/bin/busybox sh
/bin/busybox --install -s /bin
export PATH=/sbin:/bin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
mount -t tmpfs tmp /tmp
for m in can can-raw can-dev vcan; do
  insmod /lib/modules/${m}.ko || echo "SIDESTEP-VM-FAIL insmod ${m}"
done
/sbin/ip link add dev vcan0 type vcan && /sbin/ip link set vcan0 mtu 72 && /sbin/ip link set vcan0 up \
  || echo "SIDESTEP-VM-FAIL vcan0"
echo "SIDESTEP-VM-BOOTED $(cut -d' ' -f1 /proc/uptime) s"
/sbin/ip -details link show vcan0
TMPDIR=/tmp /bin/test_socketcan --gtest_color=no
echo "SIDESTEP-VM-EXIT $?"
echo "SIDESTEP-VM-UPTIME $(cut -d' ' -f1 /proc/uptime) s"
poweroff -f
INIT
chmod +x "${root}/init"
console="${work}/console.txt"
vm_boot "${work}" "${kernel_dir}" 240 -m 256
# The console without the kernel's carriage returns.
tr -d '\r' < "${console}" | sed -n '/SIDESTEP-VM-BOOTED/,$p'

verdict=PASS
grep -q "SIDESTEP-VM-FAIL" "${console}" && verdict=FAIL
grep -q "SIDESTEP-VM-EXIT 0" "${console}" || verdict=FAIL
grep -q "\[  SKIPPED \]" "${console}" && { echo "tests skipped inside the VM: they must all run there"; verdict=FAIL; }
passed=$(tr -d '\r' < "${console}" | sed -n 's/^\[  PASSED  \] \([0-9]*\) test.*/\1/p' | tail -n 1)
[ -n "${passed}" ] || verdict=FAIL
printf 'socketcan VM: %s, %s tests passed in the VM, qemu wall time %.1f s (%s from kernel start to the tests)\n' \
  "${verdict}" "${passed:-0}" "${vm_wall_s}" \
  "$(tr -d '\r' < "${console}" | sed -n 's/.*SIDESTEP-VM-BOOTED \(.*\)$/\1/p')"
[ "${verdict}" = PASS ]
