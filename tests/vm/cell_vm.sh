#!/usr/bin/env bash
# sidestep-cell end to end on a real kernel CAN stack, config3's door card,
# in one of two cases:
#   technaid  the board's own sensors, the laser's base and five Tech-IMUs
#             on a CAN bus, as the paper's configuration 3 has them;
#   gateway   the laser person and the safety controller's Flexi Soft
#             gateway on the CAN bus: the protective-stop bit cleared, the
#             gateway silent, the bus down (ip link), each followed by the
#             acknowledge button; then the reduced-speed bit.
# This machine's kernel has
# no AF_CAN, so both processes run inside the qemu VM that the SocketCAN
# tests use (tests/vm/socketcan_vm.sh): Debian's kernel, its can, can-raw,
# can-dev and vcan modules, busybox. sidestep-world serves the robot (the
# KST server emulator on the VM's loopback), the scanner (TCP) and the
# Tech-IMUs or the gateway (the emulators answering on vcan0);
# sidestep-cell opens the same board file a cell on vcan0 would, with --at
# for the world's ports. With the suit, the operator's `calibrate` goes in
# on stdin after 1 s (the session waits for the IMUs' own 6.5 s calibration
# first). candump on vcan0 logs the frames the bus carried, a peer that is
# neither process.
#
# The binaries are the host's, dynamically linked: every library ldd names
# is copied into the initramfs. The scenarios and boards sit at their
# source paths (the binaries look for them there).
#
# usage: cell_vm.sh CELL WORLD BOARD_FILE KERNEL_DIR WORK_DIR SOURCE_DIR PYTHON [technaid|gateway]
# Verdict: the checks of tests/vm/cell_vm_check.py on the summaries the VM
# prints on its console.
set -euo pipefail
cell=$1
world=$2
board=$3
kernel_dir=$4
work=$5
source_dir=$6
python=$7
case_name=${8:-technaid}
case "${case_name}" in
  technaid)
    world_args="--suit technaid --can vcan0"
    cell_input="sleep 1; echo calibrate"
    cell_seconds=28  # the door card ends about 22 s in (the IMUs calibrate first)
    ;;
  gateway)
    # World seconds; the robot starts about 1 s in.
    world_args="--gateway vcan0 --gateway-board /cells/board.yaml --gateway-stop 4 5 --gateway-silent 8 8.5"
    world_args="${world_args} --can-down 12 12.5 --gateway-ack 6.5 10 14 --gateway-reduced 15.5 18"
    cell_input=":"
    cell_seconds=20
    ;;
  *)
    echo "cell_vm.sh: unknown case ${case_name}" >&2
    exit 2
    ;;
esac

source "$(dirname "$0")/vm_common.sh"
vm_require "${kernel_dir}" candump ip

rm -rf "${work}"
root="${work}/root"
vm_root "${root}" "${kernel_dir}" cells "${source_dir}/boards/sim" "${source_dir}/boards/cells"
cp "${board}" "${root}/cells/board.yaml"
printf 'case_name=%s\nworld_args="%s"\ncell_input="%s"\ncell_seconds=%s\n' "${case_name}" "${world_args}" \
  "${cell_input}" "${cell_seconds}" > "${root}/case.sh"
cp -r "${source_dir}/boards/sim/scenarios" "${root}${source_dir}/boards/sim/"
cp "${source_dir}"/boards/cells/*.yaml "${root}${source_dir}/boards/cells/"
vm_copy "${root}" "${cell}" /bin/sidestep-cell
vm_copy "${root}" "${world}" /bin/sidestep-world
for tool in ip candump; do vm_copy "${root}" "$(command -v "${tool}")" "/sbin/${tool}"; done

cat > "${root}/init" <<'INIT'
#!/bin/busybox sh
/bin/busybox --install -s /bin
export PATH=/sbin:/bin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
# /tmp stays on the initramfs (the source tree may lie under /tmp: a tmpfs would hide it)
mkdir -p /dev/pts && mount -t devpts devpts /dev/pts
for m in can can-raw can-dev vcan; do
  insmod /lib/modules/${m}.ko || echo "SIDESTEP-VM-FAIL insmod ${m}"
done
/sbin/ip link set lo up || echo "SIDESTEP-VM-FAIL lo"
/sbin/ip link add dev vcan0 type vcan && /sbin/ip link set vcan0 up || echo "SIDESTEP-VM-FAIL vcan0"
echo "SIDESTEP-VM-BOOTED $(cut -d' ' -f1 /proc/uptime) s"
. /case.sh
# candump through the bus going down (the gateway case's fault; -D), its socket's drops counted (-d:
# DROPCOUNT lines).
/sbin/candump -D -d vcan0 > /tmp/candump.txt 2> /tmp/candump.err &
dump=$!
/bin/sidestep-world --scenario config3 --robot kst --robot-port 0 ${world_args} \
  --ports-file /tmp/ports.json --duration $((cell_seconds + 17)) --out /tmp/world 2> /tmp/world.err &
world=$!
i=0
while [ ! -f /tmp/ports.json ] && [ $i -lt 200 ]; do sleep 0.1; i=$((i + 1)); done
robot=$(sed -n 's/.*"robot":\([0-9]*\).*/\1/p' /tmp/ports.json)
laser=$(sed -n 's/.*"laser":\([0-9]*\).*/\1/p' /tmp/ports.json)
echo "SIDESTEP-VM-PORTS robot ${robot} laser ${laser}"
# The operator's lines on the cell's stdin, held open until the cell has ended (a pipeline waits for both
# sides: a writer's long sleep kept the VM up for it).
(eval "${cell_input}"; while [ ! -f /tmp/cell.exit ]; do sleep 0.1; done) | {
  /bin/sidestep-cell --board /cells/board.yaml --at robot=127.0.0.1:${robot} \
    --at laser=127.0.0.1:${laser} --log /tmp/cell --duration ${cell_seconds} 2> /tmp/cell.err
  echo $? > /tmp/cell.exit
}
echo "SIDESTEP-VM-CELL-EXIT $(cat /tmp/cell.exit)"
sleep 0.5  # the gateway notices the cell's heartbeat is gone
kill -TERM ${world}
wait ${world}
kill -TERM ${dump}
wait ${dump} 2> /dev/null || true
echo "SIDESTEP-VM-CANDUMP-LINES $(wc -l < /tmp/candump.txt)"
# (the last report's total: "DROPCOUNT: dropped N CAN frames on 'vcan0' socket (total drops T)")
echo "SIDESTEP-VM-CANDUMP-DROPS $(sed -n 's/.*total drops \([0-9]*\).*/\1/p' /tmp/candump.txt /tmp/candump.err | tail -1 | grep . || echo 0)"
grep -v DROPCOUNT /tmp/candump.err | sed 's/^/candump: /' || true
echo "SIDESTEP-VM-CANDUMP-POLLS $(grep -c '03F  *\[0\]' /tmp/candump.txt)"
for id in 080 185 285 385 485 205 701 705 085; do
  echo "SIDESTEP-VM-CANDUMP-ID ${id} $(grep -c " ${id}  *\[" /tmp/candump.txt)"
done
cat /tmp/cell.err /tmp/world.err
echo "SIDESTEP-VM-CELL-SUMMARY $(tr -d '\n' < /tmp/cell/summary.json)"
echo "SIDESTEP-VM-WORLD-SUMMARY $(tr -d '\n' < /tmp/world/summary.json)"
while read -r line; do echo "SIDESTEP-VM-EVENT ${line}"; done < /tmp/cell/events.jsonl
# The trace's header and every 25th row (once a second): what the cell did, for a failure's diagnosis.
awk -v all="${case_name}" 'NR == 1 || NR % 25 == 0 || all == "gateway"' /tmp/cell/trace.csv | while read -r line; do echo "SIDESTEP-VM-TRACE ${line}"; done
echo "SIDESTEP-VM-UPTIME $(cut -d' ' -f1 /proc/uptime) s"
poweroff -f
INIT
chmod +x "${root}/init"
boot_and_check() {
  vm_boot "${work}" "${kernel_dir}" 300 -smp 2 -m 768
  tr -d '\r' < "${work}/console.txt" > "${work}/console-clean.txt"
  grep -v "SIDESTEP-VM-EVENT\|SIDESTEP-VM-TRACE\|SUMMARY" "${work}/console-clean.txt" | sed -n '/SIDESTEP-VM-BOOTED/,$p'
  printf 'cell VM: qemu wall time %.1f s\n' "${vm_wall_s}"
  "${python}" "$(dirname "$0")/cell_vm_check.py" "${work}/console-clean.txt" "${case_name}"
}
# Exit 3 of the check: the host starved the VM (cell_vm_check.py); the first console is kept, the run made once
# more.
rc=0
boot_and_check || rc=$?
if [ "${rc}" -eq 3 ]; then
  cp "${work}/console-clean.txt" "${work}/console-host-starved.txt"
  echo "cell VM: the host starved the VM (above); once more, the first console in ${work}/console-host-starved.txt"
  rc=0
  boot_and_check || rc=$?
fi
exit "${rc}"
