#!/usr/bin/env python3
"""The verdict of tests/vm/cell_vm.sh: sidestep-cell against sidestep-world
inside the qemu VM, config3's door card with the laser and five Tech-IMUs on
vcan0. Reads the summaries and events the VM printed on its console.

  cell_vm_check.py CONSOLE
"""
import json
import sys

lines = open(sys.argv[1], errors="replace").read().splitlines()
failures = []


def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what)
    if not ok:
        failures.append(what)


def tagged(tag):
    return [l.split(tag + " ", 1)[1] for l in lines if l.startswith(tag + " ")]


def number(tag):
    v = tagged(tag)
    return int(v[-1].split()[0]) if v and v[-1].split() and v[-1].split()[0].isdigit() else -1


check(not any("SIDESTEP-VM-FAIL" in l for l in lines), "the VM booted with can, vcan and loopback")
check(number("SIDESTEP-VM-CELL-EXIT") == 0, "sidestep-cell exit 0 (%d)" % number("SIDESTEP-VM-CELL-EXIT"))
try:
    c = json.loads(tagged("SIDESTEP-VM-CELL-SUMMARY")[-1])
    w = json.loads(tagged("SIDESTEP-VM-WORLD-SUMMARY")[-1])
    ev = [json.loads(e) for e in tagged("SIDESTEP-VM-EVENT")]
except (IndexError, ValueError) as e:
    print("FAIL  the VM printed no summaries (%s)" % e)
    sys.exit(1)
ps = c.get("person_source", {})
check(c["human_source"] == "sensors" and ps.get("link") == "technaid", "the Tech-IMU suit on the laser's base")
check(c["rt_allocations"] == 0, "0 allocations on the RT thread (%d)" % c["rt_allocations"])
r = c["records"]
check(r["trace_dropped"] == 0 and r["events_dropped"] == 0 and r["scene_dropped"] == 0, "no record dropped: %s" % r)
check(w["periods_below_d_cr"] == 0 and not w["contact"],
      "the world: 0 periods below d_cr, no contact (%d, closest %.3f m)" % (w["periods_below_d_cr"], w["min_distance_m"]))
check(w["final_tcp_error_m"] < 0.005, "the task completed: the TCP %.4f m from the path's end" % w["final_tcp_error_m"])
check(c["robot"]["commands_rejected"] == 0 and w["kst"]["malformed"] == 0, "no command refused or malformed")
cal = [e for e in ev if e["source"] == "imu" and e["event"] == "calibrated"]
check(len(cal) == 1 and "ok, 5 sensors" in cal[0]["detail"], "calibrated once, every IMU (%s)" % cal)
check(ps.get("samples", 0) > 5 * 100 * 10, "the IMUs' samples came over vcan0 (%d)" % ps.get("samples", 0))
check(ps.get("base_updates", 0) > 100, "the laser placed the wearer (%d bases)" % ps.get("base_updates", 0))
check(ps.get("other_frames", -1) == 0, "no frame on vcan0 from anyone but the IMUs (%d)" % ps.get("other_frames", -1))
polls = number("SIDESTEP-VM-CANDUMP-POLLS")
check(polls > 1000 and ps.get("polls", 0) > 0 and abs(polls - ps["polls"]) <= 2,
      "candump saw the cell's polls on vcan0 (%d; the cell sent %d)" % (polls, ps.get("polls", 0)))
print("figure cell_vm: %d cycles, closest %.3f m (the world's), %d IMU samples, %d polls, %d no-reply rounds, "
      "%d CAN frames on vcan0" % (c["cycles"], w["min_distance_m"], ps.get("samples", 0), ps.get("polls", 0),
                                  ps.get("no_reply", 0), number("SIDESTEP-VM-CANDUMP-LINES")))
print("cell VM: %s" % ("FAIL" if failures else "PASS"))
sys.exit(1 if failures else 0)
