#!/usr/bin/env python3
"""One fault of issue "Safety inputs and faults", timed from sidestep-cell's
own log (ctest cell.fault.FAULT): reads the run the fault's fixture left
(tests/cell_e2e.py faults_laser, faults_robot, faults_suit, in DIR), prints

  fault FAULT: detected +X ms, ramp +Y ms, rest +Z ms

(ms after the world made the fault, tests/fault_timing.py) and checks:
  - it was detected, within the fault's own limit;
  - the stop ramp began within one cycle of the cell's stop decision: at
    once for the robot and the signals; for a person sensor, unknown is not
    empty, so the cell keeps the person (inflated at the person policy's
    speed) and the stop comes when the policy's timeout runs out after the
    last fresh estimate (person_lost, or no_sensor_data with nobody known);
  - at rest within the stopping budget (summary.json's stopping_budget_s,
    the time S_p assumes), counted in cycles after the ramp began; for the
    robot link, the robot's own controller stops it (the world's measure);
  - what the log recorded, and that the cell ran again after the `ack`
    (the signals end the run instead, exit 0).

  cell_fault_check.py DIR FAULT
"""
import json
import os
import sys

import fault_timing

DIR, FAULT = sys.argv[1:3]
failures = []


def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what)
    if not ok:
        failures.append(what)


# fault: (run, the world's fault name or "signal", the detection event, its limit after the fault (ms), or
# "stale" for a person sensor: its age limit and a sample period, 400 ms at most)
FAULTS = {
    "scanner_stalls": ("faults_laser", "laser_silent", ("person", "no_data"), "stale"),
    "scanner_cable": ("faults_laser", "laser_drop", ("laser", "disconnected"), "stale"),
    "scanner_garbage": ("faults_laser", "laser_garbage", ("person", "no_data"), "stale"),
    "sigint": ("faults_laser", "signal", ("cell", "stop"), 60),
    "robot_link_lost": ("faults_robot", "robot_silent", ("robot", "link_stopped"), 150),
    "quality_falls": ("faults_robot", "robot_lossy", ("robot", "link_stopped"), 2500),
    "sigterm": ("faults_robot", "signal", ("cell", "stop"), 60),
    "imu_stale": ("faults_suit", "imu_silent", ("imu", "stale"), "stale"),
    "imu_corrupt": ("faults_suit", "imu_corrupt", ("imu", "stale"), "stale"),
}
run, world_fault, (src, what), limit = FAULTS[FAULT]
base = os.path.join(DIR, run)
log = os.path.join(base, "cell")
c = json.load(open(os.path.join(log, "summary.json")))
w = json.load(open(os.path.join(base, "world", "summary.json")))
ev = [json.loads(line) for line in open(os.path.join(log, "events.jsonl"))]
rows_text = open(os.path.join(log, "trace.csv")).read().splitlines()
head = rows_text[0].split(",")
rows = [dict(zip(head, r.split(","))) for r in rows_text[1:]]
period = 1.0 / c["rate_hz"]
if world_fault == "signal":
    fault_ns = json.load(open(os.path.join(base, "signal.json")))["t_ns"]
else:
    fault_ns = next((f["t_ns"] for f in w["faults"] if f["fault"] == world_fault), None)
check(fault_ns is not None, "the world made the fault %s" % world_fault)
if fault_ns is None:
    sys.exit(1)
t = fault_timing.timing(c["t0_monotonic_ns"], fault_ns, ev, rows,
                        lambda e: e["source"] == src and e["event"] == what and
                        (what != "stop" or e["detail"] == "requested"))
robot_fault = src == "robot"
if robot_fault:
    # The cell cannot command a robot whose link is down: it holds at once
    # (its override 0, latched), the controller brakes the robot.
    t["ramp_s"], t["ramp_ms"] = t["detected_s"], t["detected_ms"]
    rest = next((f["t_ns"] for f in w["faults"] if f["fault"] == "robot_rest" and f["t_ns"] >= fault_ns), None)
    t["rest_ms"] = None if rest is None else (rest - fault_ns) * 1e-6
print(fault_timing.line(FAULT, t))
sensor = limit == "stale"
if sensor:
    # The source's own age limit (the board's stale_after_s), one scan or sample period, one cycle, and this machine.
    limit = 400
check(t["detected_ms"] is not None and t["detected_ms"] <= limit,
      "detected within %d ms (%s)" % (limit, t["event"]))
if t["detected_s"] is None:
    print("cell.fault.%s: FAIL" % FAULT)
    sys.exit(1)
stop = next((e for e in ev if e["t_s"] >= t["detected_s"] - 1e-6 and e["source"] == "cell" and e["event"] == "stop"),
            None)
check(stop is not None, "the log: the cell's stop (%s)" % stop)
if sensor and stop is not None and stop["detail"] == "sensor_lost":
    # One worn sensor stale: its segment is a reach sphere (the person stays bounded) until the person policy's
    # timeout beyond the sensor's own; then the stop.
    hold = c["estimate"]["sensor_timeout_s"] + c["person_policy"]["timeout_s"]
    check(t["ramp_s"] is not None and t["ramp_s"] - t["t_fault_s"] <= hold + period + 0.02 + 1e-6,
          "the ramp began when the sensor had been stale for the policy's %.2f s (%.3f s after the fault)" % (
              hold, (t["ramp_s"] or 0) - t["t_fault_s"]))
elif sensor and stop is not None:
    fresh = [float(r["t_s"]) for r in rows if float(r["t_s"]) < t["detected_s"] and r["report"] != "no_data"]
    reason = stop["detail"]
    pp = c["person_policy"]
    # The timeout counts from the estimate's last sample, plus the age the estimate's latency bound allows it.
    hold = (pp["timeout_s"] if reason == "person_lost" else pp["sensor_timeout_s"]) + c["estimate"]["latency_s"]
    check(reason in ("person_lost", "no_sensor_data"), "the person policy's stop (%s)" % reason)
    # (the last sample may have come between that cycle and the next: one more cycle)
    check(bool(fresh) and t["ramp_s"] is not None and t["ramp_s"] - fresh[-1] <= hold + 2 * period + 1e-6,
          "the ramp began when the policy's %.3f s after the last fresh estimate ran out (%.3f s after it)" % (
              hold, (t["ramp_s"] or 0) - (fresh[-1] if fresh else 0)))
if not robot_fault:
    check(t["ramp_s"] is not None and stop is not None and abs(t["ramp_s"] - stop["t_s"]) <= period + 1e-6,
          "the ramp began within one cycle of the stop decision")
    check(fault_timing.at_rest_within(t, c["stopping_budget_s"], period),
          "at rest within the stopping budget, %.3f s (%s cycles after the ramp began)" % (
              c["stopping_budget_s"], t["cycles"]))
else:
    check(t["rest_ms"] is not None and t["rest_ms"] - t["detected_ms"] <= 1e3 * c["stopping_budget_s"],
          "the robot at rest within the stopping budget of the detection (the controller's own stop)")
if world_fault == "signal":
    check(c["end"] == "ended as asked" and c["exit_code"] == 0, "the signal ended the run, exit 0 (%s)" % c["end"])
else:
    later = [e for e in ev if e["t_s"] > t["detected_s"]]
    ack = next((e for e in later if e["source"] == "operator" and e["event"] == "ack" and e["detail"] in
                ("restarted", "restarting the robot link")), None)
    running = next((e for e in later if ack is not None and e["t_s"] >= ack["t_s"] and e["source"] == "cell" and
                    e["event"] == "running"), None)
    check(ack is not None and running is not None, "restarted after the ack (%s, then %s)" % (ack, running))
print("cell.fault.%s: %s" % (FAULT, "FAIL" if failures else "PASS"))
sys.exit(1 if failures else 0)
