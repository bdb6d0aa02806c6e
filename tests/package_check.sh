#!/bin/bash
# The cell's Debian package (CPack), from a built tree: it holds the
# programs, the shipped boards and the systemd unit, declares its
# architecture, and its sidestep-cell runs (under qemu-user on a cross
# build) and accepts every shipped board: ctest cell.package.
#   package_check.sh BUILD_DIR BOARD EXPECTED_ARCH [EMULATOR...]
set -euo pipefail
build=$1 board=$2 arch=$3
shift 3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
check() { if eval "$1"; then echo "ok    $2"; else echo "FAIL  $2"; fail=1; fi; }
(cd "$build" && cpack -G DEB -B "$tmp/out" >/dev/null)
deb=$(ls "$tmp"/out/sidestep-cell_*_"$arch".deb)
check "[ -f '$deb' ]" "cpack made $(basename "$deb")"
check "[ \"\$(dpkg-deb -f '$deb' Architecture)\" = '$arch' ]" "its architecture is $arch"
check "dpkg-deb -f '$deb' Depends | grep -q libstdc++6" "it depends on the C++ runtime: $(dpkg-deb -f "$deb" Depends)"
dpkg-deb -x "$deb" "$tmp/root"
for f in usr/bin/sidestep-cell usr/bin/sidestep-robot usr/bin/sidestep-scan usr/bin/sidestep-imu \
  usr/share/sidestep/cells/paper-c3-door-card.yaml usr/lib/systemd/system/sidestep-cell@.service \
  usr/share/doc/sidestep-cell/cell.md; do
  check "[ -e '$tmp/root/$f' ]" "the package holds /$f"
done
check "grep -q '^Restart=no' '$tmp/root/usr/lib/systemd/system/sidestep-cell@.service'" "the unit restarts nothing by itself"
check "grep -q '^ExecStart=.* --operator /run/sidestep-cell/%i/operator' '$tmp/root/usr/lib/systemd/system/sidestep-cell@.service'" "the unit takes the operator's lines on a named pipe (no stdin under systemd)"
check "grep -q '^LimitMEMLOCK=infinity' '$tmp/root/usr/lib/systemd/system/sidestep-cell@.service' && grep -q '^LimitRTPRIO=' '$tmp/root/usr/lib/systemd/system/sidestep-cell@.service'" "the unit sets the real-time limits"
out=$("$@" "$tmp/root/usr/bin/sidestep-cell" --board "$board" --dry-run --at robot=10.0.0.2:30222)
check "echo '$out' | grep -q '\"port\": 30222'" "the packaged sidestep-cell --dry-run resolves a board and an override"
# Every packaged board: read, resolved and accepted as a cell.
for b in "$tmp"/root/usr/share/sidestep/cells/*.yaml; do
  name=$(basename "$b" .yaml)
  set +e
  out=$("$@" "$tmp/root/usr/bin/sidestep-cell" --board "$b" --dry-run 2>&1)
  rc=$?
  set -e
  check "[ $rc -eq 0 ] && echo '$out' | grep -q '\"board\": \"$name\"' && echo '$out' | grep -q '\"robot\"'" \
    "the packaged board $name is read, printed and accepted (exit $rc)"
done
[ $fail -eq 0 ] && echo "package check: passed" || echo "package check: failed"
exit $fail
