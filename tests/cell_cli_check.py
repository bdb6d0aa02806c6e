#!/usr/bin/env python3
"""sidestep-cell's command line: --dry-run, --at, and the exact exit codes
(the CLI kit's: 0 ok, 1 usage, 2 cannot connect). A bad board or override
is refused with the field's name before any device is opened.

  cell_cli_check.py CELL BOARDS_DIR
"""
import json
import os
import subprocess
import sys
import tempfile

CELL, BOARDS = sys.argv[1:3]
FRI = os.path.join(BOARDS, "e2e-c3-laser-fri.yaml")
KST = os.path.join(BOARDS, "e2e-c3-laser-kst.yaml")
failures = []


def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what)
    if not ok:
        failures.append(what)


def cell(*args, timeout=30):
    p = subprocess.run([CELL, *args], capture_output=True, text=True, timeout=timeout)
    return p.returncode, p.stdout, p.stderr


rc, out, err = cell("--help")
check(rc == 0 and "--board" in out and "Exit status" in out, "--help: exit 0, the options and the exit codes")

rc, out, err = cell("--board", FRI, "--dry-run", "--at", "robot=10.0.0.2:30222", "--at", "laser=10.0.0.3")
check(rc == 0, "--dry-run: exit 0 (%d: %s)" % (rc, err.strip()))
conf = json.loads(out)
check(conf["devices"]["robot"] == {"type": "fri", "address": "10.0.0.2", "port": 30222, "framing": "crc32"},
      "--at robot=HOST:PORT: the controller's address and the local FRI port (%s)" % conf["devices"]["robot"])
check(conf["devices"]["laser"]["address"] == "10.0.0.3" and conf["devices"]["laser"]["port"] == 2112,
      "--at laser=HOST: the address, the board's port stays")
check("devices.laser.port = 2112" in conf["defaults"] and "devices.laser.stale_after_s = 0.25" in conf["defaults"],
      "--dry-run lists the defaults that applied (%s)" % conf["defaults"])

for args, code, text, what in [
    (["--board", FRI, "--at", "robot=10.0.0.2:30200x"], 1, "--at robot: bad port", "a bad port"),
    (["--board", FRI, "--at", "camera=10.0.0.2"], 1, "no device named camera", "an unknown device"),
    (["--board", FRI, "--at", "robot"], 1, "NAME=ADDRESS", "an override without '='"),
    (["--board", "no-such-board"], 1, "no board 'no-such-board'", "a missing board"),
    (["--board", FRI, "--duration", "-1"], 1, "--duration", "a negative duration"),
    (["--board", FRI, "--frobnicate"], 1, "frobnicate", "an unknown option"),
]:
    rc, out, err = cell(*args)
    check(rc == code and text in err, "%s: exit %d (%d), says '%s' (%s)" % (what, code, rc, text, err.strip()[:120]))

with tempfile.TemporaryDirectory() as tmp:
    bad = os.path.join(tmp, "bad.yaml")
    with open(FRI) as f:
        text = f.read()
    for old, new, field in [
        ("rate_hz: 1000", "rate_hz: 300", "rate_hz: FRI runs at 1000 / N Hz"),
        ("floor_z_m: -0.85\n", "", "floor_z_m: required with a laser"),
        ("  laser: {type: sick_tim, address: 127.0.0.1}\n", "", "devices: no person sensor"),
        ("framing: crc32", "framing: crc33", "devices.robot.framing: 'crc33' (bare or crc32)"),
        ("  robot: {type: fri, address: 127.0.0.1, framing: crc32}\n", "", "devices.robot: required"),
    ]:
        with open(bad, "w") as f:
            f.write(text.replace(old, new))
        rc, out, err = cell("--board", bad, "--log", os.path.join(tmp, "log"))
        check(rc == 1 and field in err, "a board with %s: exit 1, names the field (%s)" % (field, err.strip()[:140]))
        check(not os.path.exists(os.path.join(tmp, "log")), "  and nothing was opened (no log)")
    # The suits: five MTi ttys or a CAN interface, and the laser to place the wearer.
    xbus = os.path.join(BOARDS, "e2e-c3-xbus-kst.yaml")
    technaid = os.path.join(BOARDS, "e2e-c3-technaid-kst.yaml")
    rc, out, err = cell("--board", technaid, "--dry-run", "--at", "imu=can:can1")
    check(rc == 0 and json.loads(out)["devices"]["imu"]["can"] == "can1", "--at imu=can:can1 on a Tech-IMU suit")
    rc, out, err = cell("--board", xbus, "--dry-run", "--at", "imu=/dev/rfcomm0,/dev/rfcomm1,/dev/rfcomm2,/dev/rfcomm3")
    check(rc == 1 and "five tty paths" in err, "an Xbus suit with four ttys: exit 1, says five (%s)" % err.strip()[:120])
    with open(xbus) as f:
        text = f.read()
    for old, new, field in [
        ("  laser: {type: sick_tim, address: 127.0.0.1}\n", "", "an IMU suit needs the laser"),
        ("calibration_heading_deg: 180", "calibration_pose: n_pose", "imu_suit.calibration_heading_deg: required"),
        ("link: xbus", "link: technaid", "devices.imu: the imu is xbus, but imu_suit.link is technaid"),
    ]:
        with open(bad, "w") as f:
            f.write(text.replace(old, new))
        rc, out, err = cell("--board", bad, "--log", os.path.join(tmp, "log"))
        check(rc == 1 and field in err, "a suit board with %s: exit 1, names the field (%s)" % (field, err.strip()[:140]))
        check(not os.path.exists(os.path.join(tmp, "log")), "  and nothing was opened (no log)")
    # Every shipped board runs as a cell as it is (its example addresses).
    shipped = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "boards", "cells")
    for name in sorted(os.listdir(shipped)):
        rc, out, err = cell("--board", os.path.join(shipped, name), "--dry-run")
        check(rc == 0, "the shipped board %s: --dry-run exit 0 (%s)" % (name, err.strip()[:140]))
    # KST with nobody listening: the robot cannot be reached, exit 2, and the log says why.
    log = os.path.join(tmp, "kst-log")
    rc, out, err = cell("--board", KST, "--at", "robot=127.0.0.1:9", "--at", "laser=127.0.0.1:9", "--log", log,
                        "--no-stdin", "--duration", "5")
    check(rc == 2, "KST with nobody at the address: exit 2 (%d)" % rc)
    with open(os.path.join(log, "events.jsonl")) as f:
        ev = [json.loads(line) for line in f]
    check(any(e["source"] == "robot" and e["event"] == "cannot_start" for e in ev),
          "the log says the robot link could not start")

print("cell cli check: %s" % ("passed" if not failures else "%d failures" % len(failures)))
sys.exit(1 if failures else 0)
