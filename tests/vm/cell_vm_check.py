#!/usr/bin/env python3
"""The verdict of tests/vm/cell_vm.sh: sidestep-cell against sidestep-world
inside the qemu VM, config3's door card on vcan0: with the laser and five
Tech-IMUs (technaid), or with the laser and the safety controller's Flexi
Soft gateway (gateway). Reads the summaries, events and trace the VM printed
on its console.

  cell_vm_check.py CONSOLE [technaid|gateway] [FAULT]

With FAULT (gateway only: protective_stop_bit, gateway_heartbeat_lost,
can_silence), only
that fault's timing is checked and printed (ctest cell.fault.FAULT, on the
console cell.vm.kst_gateway left).

Exit 3 (gateway, without FAULT): the cell stopped on a safety link the world
did not break, each time while the VM's host had left the world's loop
unrun for 30 ms or more (the gateway's data goes stale after 50 ms): the
run says nothing of the cell, and cell_vm.sh runs it once more.
"""
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import fault_timing  # noqa: E402

lines = open(sys.argv[1], errors="replace").read().splitlines()
case = sys.argv[2] if len(sys.argv) > 2 else "technaid"
only = sys.argv[3] if len(sys.argv) > 3 else None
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
trace_lines = tagged("SIDESTEP-VM-TRACE")
head = trace_lines[0].split(",") if trace_lines else []
rows = [dict(zip(head, t.split(","))) for t in trace_lines[1:]]
period_s = 1.0 / c["rate_hz"]


def starved_link_faults():
    """The cell's safety-link faults outside the world's own (the gateway silent, the bus down: from their start
    to 1 s after their end), each paired with the world's loop stall that explains it (the fault within the
    stall, or 0.1 s after it): ([(t_s, stall_ms)], the unexplained ones' times)."""
    t0 = c["t0_monotonic_ns"]
    made = sorted(((f["t_ns"] - t0) * 1e-9, f["fault"]) for f in w["faults"])
    windows, opened = [], {}
    for t, f in made:
        if f in ("gateway_silent", "can_down", "can_down_failed"):
            opened[f.split("_failed")[0]] = t
        elif f in ("gateway_back", "can_up"):
            key = "gateway_silent" if f == "gateway_back" else "can_down"
            windows.append((opened.pop(key, t), t))
    windows += [(t, 1e9) for t in opened.values()]
    stalls = [((t_ns - t0) * 1e-9, gap_ms) for t_ns, gap_ms in w.get("loop_stalls", [])]
    explained, unexplained = [], []
    for e in ev:
        if e["source"] != "safety" or e["event"] != "safety_link":
            continue
        if any(a - 0.05 <= e["t_s"] <= b + 1.0 for a, b in windows):
            continue
        s = [g for t, g in stalls if t - g * 1e-3 - 0.01 <= e["t_s"] <= t + 0.1]
        if s:
            explained.append((e["t_s"], max(s)))
        else:
            unexplained.append(e["t_s"])
    return explained, unexplained


if case == "gateway" and only is None:
    starved, unexplained = starved_link_faults()
    if starved and not unexplained:
        print("host  the VM's host starved the world: the cell stopped on a stale safety link at %s s, each while "
              "the world's loop went unrun (%s ms); its longest pass %.1f ms" % (
                  ", ".join("%.2f" % t for t, _ in starved), ", ".join("%.0f" % g for _, g in starved),
                  w.get("max_loop_gap_ms", -1)))
        sys.exit(3)
    if unexplained:
        print("note  safety-link faults the world did not make, without a stall of its loop: %s s (%s)" % (
            ", ".join("%.2f" % t for t in unexplained), w.get("loop_stalls")))


def fault_check(name, world_fault, detects, detect_limit_ms):
    """One fault's line and its checks: detected within its limit, the ramp
    in the cycle of the detection, at rest within the stopping budget."""
    f = [x for x in w["faults"] if x["fault"] == world_fault]
    if not f:
        check(False, "the world made the fault %s" % world_fault)
        return
    t = fault_timing.timing(c["t0_monotonic_ns"], f[0]["t_ns"], ev, rows, detects)
    print(fault_timing.line(name, t))
    check(t["detected_ms"] is not None and 0 <= t["detected_ms"] <= detect_limit_ms,
          "%s detected within %.0f ms (%s)" % (name, detect_limit_ms, t["event"]))
    check(t["ramp_s"] is not None and t["ramp_s"] - t["detected_s"] <= period_s + 1e-6,
          "%s: the ramp began within one cycle of the detection" % name)
    check(fault_timing.at_rest_within(t, c["stopping_budget_s"], period_s),
          "%s: at rest within the stopping budget, %.3f s (%s cycles after the ramp began)" % (
              name, c["stopping_budget_s"], t["cycles"]))


if case == "gateway":
    sio = c.get("safety", {})
    if only is None:
        check(c["rt_allocations"] == 0, "0 allocations on the RT thread (%d)" % c["rt_allocations"])
        check(sio.get("configurations", 0) >= 1 and sio.get("state") == "operational",
              "the cell configured the gateway and ran it Operational (%s)" % sio)
        check(sio.get("bad_pdos", -1) == 0 and sio.get("bad_frames", -1) == 0 and sio.get("foreign_frames", -1) == 0,
              "no bad PDO, bad frame or stranger's frame on vcan0 (%s)" % sio)
        acks = [e for e in ev if e["source"] == "safety" and e["event"] == "ack"]
        check([a["detail"] for a in acks] == ["restarted"] * 3,
              "the acknowledge button restarted the cell after each stop (%s)" % [a["detail"] for a in acks])
        check(c["acks"]["restarted"] == 3, "three restarts on the button (%s)" % c["acks"])
        ids = {t.split()[0]: int(t.split()[1]) for t in tagged("SIDESTEP-VM-CANDUMP-ID")}
        tpdos = sum(ids.get(i, 0) for i in ("185", "285", "385", "485"))
        # Both sides count a frame as sent when the bus took it. candump runs through the bus going down (-D)
        # and reports what its socket dropped (-d); it is stopped after both processes, and may leave the last
        # cycle or two unread (SIGTERM): a SYNC and its four TxPDOs each.
        drops = number("SIDESTEP-VM-CANDUMP-DROPS")
        check(0 <= sio.get("syncs", 0) - ids.get("080", 0) <= drops + 2,
              "candump saw the cell's SYNCs (%d; the cell sent %d; candump dropped %d frames)" % (
                  ids.get("080", 0), sio.get("syncs", 0), drops))
        check(0 <= w["gateway"]["tpdos"] - tpdos <= drops + 8 and 0.9 * tpdos <= sio.get("tpdos", 0),
              "the gateway's TxPDOs on the wire (%d) are what it sent (%d; %d not sent, the bus down or the "
              "gateway silent) and the cell took (%d)" % (tpdos, w["gateway"]["tpdos"],
                                                          w["gateway"].get("tpdos_not_sent", -1), sio.get("tpdos", 0)))
        check(ids.get("205", 0) > 1000 and ids.get("701", 0) > 500,
              "the cell's RxPDO1 and heartbeat on the wire (%d, %d)" % (ids.get("205", 0), ids.get("701", 0)))
        check(w["gateway"]["cable_breaks"] >= 1 and w["gateway"]["cell_state_byte"] == 0,
              "the cell gone, the gateway zeroed its data and reported the cable break (%s)" % w["gateway"])
        # (20 s: the task is not done; the world's measure holds over the whole run)
        check(w["periods_below_d_cr"] == 0 and not w["contact"], "the world: 0 periods below d_cr, no contact (%.3f m)"
              % w["min_distance_m"])
        check(c["robot"]["commands_rejected"] == 0 and w["kst"]["malformed"] == 0, "no command refused or malformed")
        check(number("SIDESTEP-VM-CELL-EXIT") == 0, "sidestep-cell exit 0")
        # The reduced-speed bit: the override falls to the board's 0.25 at the ramp's rate, stays there, and comes
        # back when the bit does; no stop.
        red = [x for x in w["faults"] if x["fault"] in ("reduced_speed", "reduced_speed_end")]
        if len(red) == 2:
            t_on, t_off = [(x["t_ns"] - c["t0_monotonic_ns"]) * 1e-9 for x in red]
            during = [float(r["override"]) for r in rows if t_on + 0.3 <= float(r["t_s"]) <= t_off]
            after = [float(r["override"]) for r in rows if t_off + 0.4 <= float(r["t_s"]) <= t_off + 1.5]
            stops = [r for r in rows if t_on <= float(r["t_s"]) <= t_off + 1.5 and r["stop_reason"] != "none"]
            check(bool(during) and max(during) <= 0.25 + 1e-9 and min(during) >= 0.25 - 1e-9 and not stops,
                  "reduced speed: the override held at 0.25, no stop (%s)" % sorted(set(during))[:4])
            check(bool(after) and min(after) == 1.0, "and back to 1 after the bit (%s)" % sorted(set(after))[:3])
        else:
            check(False, "the world set the reduced-speed bit (%s)" % red)
    sync_ms = 10
    if only in (None, "protective_stop_bit"):
        fault_check("protective_stop_bit", "protective_stop",
                    lambda e: e["source"] == "safety" and e["event"] == "safety_stop", sync_ms + 1e3 * period_s + 30)
    age_ms = 50  # the board's devices.safety.stale_after_s
    if only in (None, "gateway_heartbeat_lost"):
        fault_check("gateway_heartbeat_lost", "gateway_silent",
                    lambda e: e["source"] == "safety" and e["event"] == "safety_link",
                    age_ms + sync_ms + 1e3 * period_s + 30)
    if only in (None, "can_silence"):
        fault_check("can_silence", "can_down",
                    lambda e: e["source"] == "safety" and e["event"] == "safety_link",
                    age_ms + sync_ms + 1e3 * period_s + 30)
    print("cell VM (gateway%s): %s" % (" " + only if only else "", "FAIL" if failures else "PASS"))
    sys.exit(1 if failures else 0)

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
