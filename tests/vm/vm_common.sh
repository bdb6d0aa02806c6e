# The qemu VM of the SocketCAN and cell tests (sourced by socketcan_vm.sh
# and cell_vm.sh): Debian's kernel with its CAN modules, an initramfs with
# busybox, and the host's binaries with every library ldd names.

# vm_require KERNEL_DIR TOOL...: the tools on PATH and the kernel, or exit 1.
vm_require() {
  local kernel_dir=$1 tool
  shift
  for tool in qemu-system-x86_64 busybox cpio "$@"; do
    if ! command -v "${tool}" >/dev/null; then
      echo "FAIL: ${tool} is missing: run tests/run.sh, or source tests/deps.sh and call sidestep_install_deps" >&2
      exit 1
    fi
  done
  if [ ! -f "${kernel_dir}/vmlinuz" ]; then
    echo "FAIL: no kernel in ${kernel_dir}: source tests/deps.sh and call sidestep_vm_kernel" >&2
    exit 1
  fi
}

# vm_root ROOT KERNEL_DIR DIR...: a fresh root with busybox, the kernel's
# modules in /lib/modules and the named directories.
vm_root() {
  local root=$1 kernel_dir=$2
  shift 2
  mkdir -p "${root}"/{bin,sbin,lib/modules,proc,sys,dev,tmp,run}
  for d in "$@"; do mkdir -p "${root}/${d}"; done
  cp "$(command -v busybox)" "${root}/bin/busybox"
  cp "${kernel_dir}"/*.ko "${root}/lib/modules/"
}

# vm_copy ROOT PATH DEST: a dynamically linked binary at DEST in the root,
# with every library ldd names at its own path.
vm_copy() {
  local root=$1 lib
  cp "$2" "${root}$3"
  for lib in $(ldd "$2" | grep -o '/[^ ]*'); do
    mkdir -p "${root}$(dirname "${lib}")"
    cp -n "${lib}" "${root}${lib}"
  done
}

# vm_boot WORK KERNEL_DIR TIMEOUT_S QEMU_ARG...: packs WORK/root, boots it
# (its /init runs and powers off) with the console in WORK/console.txt, and
# sets vm_wall_s to qemu's wall time. qemu's exit code is always 0: the
# verdict is the console's.
vm_boot() {
  local work=$1 kernel_dir=$2 timeout_s=$3 start end
  shift 3
  (cd "${work}/root" && find . | cpio -o -H newc --quiet) | gzip -1 > "${work}/initramfs.gz"
  start=$(date +%s.%N)
  timeout "${timeout_s}" qemu-system-x86_64 -accel tcg "$@" -nographic -no-reboot -nic none \
    -kernel "${kernel_dir}/vmlinuz" -initrd "${work}/initramfs.gz" \
    -append 'console=ttyS0 panic=-1 quiet' > "${work}/console.txt" 2>&1 || true
  end=$(date +%s.%N)
  vm_wall_s=$(echo "${end} - ${start}" | bc)
}
