#!/usr/bin/env python3
"""sidestep-robot against its emulators on loopback: the exit codes the
tool promises (0 ok, 1 usage, 2 cannot connect, 4 link lost is covered by
the driver tests), the JSON lines' fields, and the jog: the measured joint
goes out by the asked angle and comes back.

usage: robot_tool_check.py SIDESTEP_ROBOT
"""
import json
import math
import subprocess
import sys

tool = sys.argv[1]
failures = []


def run(args, timeout=60):
    p = subprocess.run([tool] + args, capture_output=True, text=True, timeout=timeout)
    return p.returncode, p.stdout, p.stderr


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAILED:", what)


# --read over KST, JSON: one object per cycle, then the summary.
rc, out, err = run(["x", "--link", "kst", "--emulate", "--count", "10", "--json"])
check(rc == 0, "kst --read exits 0 (got %d: %s)" % (rc, err))
lines = [json.loads(l) for l in out.splitlines()]
cycles = [l for l in lines if "q_rad" in l]
check(len(cycles) == 10, "kst: 10 cycle lines (got %d)" % len(cycles))
check(all(set(l) == {"t_s", "state", "q_rad"} and len(l["q_rad"]) == 7 for l in cycles), "kst: the line fields")
summary = lines[-1].get("summary", {})
check(summary.get("commands_sent") == 10 and summary.get("lost") == 0, "kst: 10 sent, 0 lost: %s" % summary)
check(summary.get("allocations_while_streaming") == 0, "kst: no allocation while streaming")

# The jog over KST: joint 2 out by 4 degrees and back.
rc, out, err = run(["x", "--link", "kst", "--emulate", "--jog", "2", "4", "--speed", "10", "--json"])
check(rc == 0, "kst --jog exits 0 (got %d: %s)" % (rc, err))
q2 = [l["q_rad"][1] for l in map(json.loads, out.splitlines()) if "q_rad" in l]
peak = max(q2) - q2[0]
check(abs(peak - math.radians(4)) < math.radians(0.3), "kst jog: peak %.3f deg" % math.degrees(peak))
check(abs(q2[-1] - q2[0]) < math.radians(0.05), "kst jog: back within 0.05 deg")

# --read over FRI at 5 ms, 2.7 framing: quality and sequence too.
rc, out, err = run(["x", "--link", "fri", "--emulate", "--rate", "200", "--framing", "crc32", "--count", "40",
                    "--json"])
check(rc == 0, "fri --read exits 0 (got %d: %s)" % (rc, err))
lines = [json.loads(l) for l in out.splitlines()]
cycles = [l for l in lines if "q_rad" in l]
emulator = [l["emulator"] for l in lines if "emulator" in l]
check(len(emulator) == 1 and 0 < emulator[0]["round_trip_p50_ms"] <= emulator[0]["round_trip_p99_ms"],
      "fri: the emulator's round trip p50 <= p99: %s" % emulator)
check(len(cycles) == 40 and all(set(l) == {"t_s", "state", "q_rad", "quality", "sequence"} for l in cycles),
      "fri: 40 lines with quality and sequence")
check(all(l["state"] == "COMMANDING_ACTIVE" for l in cycles), "fri: COMMANDING_ACTIVE throughout")
seq = [l["sequence"] for l in cycles]
check(all(b > a for a, b in zip(seq, seq[1:])), "fri: sequence counters increase")

# Refusals and failures.
rc, _, err = run(["x", "--link", "kst", "--emulate", "--jog", "2", "15"])
check(rc == 1, "a jog over 10 degrees is refused with 1 (got %d)" % rc)
rc, _, err = run(["x", "--link", "kst", "--emulate", "--jog", "2", "-9"])  # joint 2 at 0.35 rad: fine
check(rc == 0, "a jog of -9 degrees on joint 2 is allowed (got %d: %s)" % (rc, err))
rc, _, err = run(["x", "--link", "kst", "--emulate", "--jog", "8", "2"])
check(rc == 1, "joint 8 is refused with 1 (got %d)" % rc)
rc, _, err = run(["127.0.0.1:1", "--link", "kst"])
check(rc == 2, "nobody listening: exit 2 (got %d)" % rc)
rc, _, err = run(["x", "--link", "spi"])
check(rc == 1, "an unknown link is a usage error: exit 1 (got %d)" % rc)
for bad in ["x:30200x", "x:0", "x:65536", "x:", ":30200", "x:-1"]:
    rc, _, err = run([bad, "--link", "fri", "--read"])
    check(rc == 1, "%s is a bad HOST:PORT: exit 1 (got %d: %s)" % (bad, rc, err))
rc, _, err = run(["x", "--link", "kst", "--no-such-option"])
check(rc == 1, "an unknown option is exit 1, not CLI11's own code (got %d)" % rc)
rc, out, _ = run(["--help"])
check(rc == 0 and "Exit status:" in out, "--help exits 0 and documents the exit codes (got %d)" % rc)

print("robot tool check: %d failures" % len(failures))
sys.exit(1 if failures else 0)
