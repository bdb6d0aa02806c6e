#!/usr/bin/env python3
"""sidestep-cell end to end: the cell and the world (sidestep-world: the robot
and the person, emulated on real time) as two processes talking real bytes
over loopback. The world measures the promise itself: the distance from the
emulated robot's own joint positions to the true person, every control
period.

  cell_e2e.py CELL WORLD BOARDS_DIR CASE

A run whose robot link stopped although the world made no robot fault, just
after the host left the cell's RT thread without its cycles for 10 ms or more
(its trace shows the gaps), is run once more and says so; the first run's logs
stay beside the rerun's. Without such a stall the drop fails the case.

Cases (ctest cell.e2e.CASE):
  fri_laser    config3's door card over FRI 2.7 at 1 kHz with the laser person:
               the task completes, 0 periods below d_cr, 0 allocations on the
               RT thread, every record logged, no command refused
  kst_laser    the same over KST DirectServo at 25 Hz
  no_sensor    the board's own laser address has nobody behind it: the robot never
               leaves its measured position, the cell answers every cycle,
               and the log says why
  kst_liberty  config1-xy's cell over KST, the person wearing a Liberty on a pty,
               calibrated on the operator's `calibrate`: no motion before it,
               the task completes, 0 periods below d_cr
  fri_xbus     config3's door card over FRI 2.7 at 1 kHz with the board's
               sensors as the paper has them: the laser gives the base, five
               IMUs the posture (Xsens MTis, each on a pty; the Tech-IMUs on CAN
               run in the qemu VM: tests/vm/cell_vm.sh); calibrated on the
               operator's word (over KST: faults_suit; a documented run, not
               a ctest: the per-commit budget)
  kst_bystander  two people (two-coworkers): the suit's wearer reaches in from
               the side, a bystander seen by the laser only walks past in
               front; both are bodies of the cell, 0 periods below d_cr from
               either
  bad_input    bad datagrams on the FRI port (random bytes; a right 2.7 length and
               CRC around random content) from the controller's own address and
               port, from another port and from another address (127.0.0.2):
               each refused and counted, the link held, no command beyond the
               limits
  ack          the scanner stalls mid-motion: the cell stops and holds; the
               scans come back and it still holds; an `ack` on stdin while the
               data is stale is refused, one after it restarts the robot
  faults_laser, faults_robot, faults_suit
               the fault runs (ctest fixtures): each makes several faults of
               issue "Safety inputs and faults" in turn, each followed by an
               `ack`, and leaves its logs in CELL_E2E_KEEP for the
               cell.fault.* checks (tests/cell_fault_check.py): the scanner
               stalled, its cable pulled, garbage mid-telegram, SIGINT; the
               FRI link lost and its quality falling, each restarted by an
               `ack` through the operator's pipe (as under systemd) from its
               measured position on the ramp, then SIGTERM mid-motion (the
               ramp, the robot at rest, exit 0, the log complete); over KST
               with the Xbus suit (calibrated on the word), one MTi silent
               and one corrupt, the task completed
  soak         config3's door card as a cyclic task (the path closed, --repeat)
               over FRI at 1 kHz for CELL_E2E_SECONDS (60; the documented hour:
               3600), the person coming and going every 12 s: 0 records lost,
               0 allocations on the RT thread, resident memory flat after the
               warm-up (a minute, or a third of a shorter run), the overruns and
               the whole run's latency histogram reported
  latency      (a documented command, not a ctest) the FRI run at 1 kHz for
               CELL_E2E_SECONDS (30) with cyclictest beside it: the turnaround,
               the scan-to-command latency and the RT thread's wake-up jitter
               next to cyclictest's
"""
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time

CELL, WORLD, BOARDS, CASE = sys.argv[1:5]
failures = []
# The emulated robot refuses a step beyond its speed limit by more than this
# (drivers/kuka_fri/emulator: 1 + 1e-9, for the rounding of a step commanded at
# the limit itself); the cell commands up to the limit, never beyond it.
STEP_RATIO_REFUSED = 1.0 + 1e-9


def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what)
    if not ok:
        failures.append(what)


def load(path):
    with open(path) as f:
        return json.load(f)


# The host's stall: the cell's RT thread (SCHED_FIFO) without its cycles for this long in all. On a cell PC that
# is the PC failing, and the robot's controller drops the link as it must; this shared VM's hypervisor now and
# then takes a core away for that long.
HOST_STALL_MS = 10.0


def stall_before_drop_ms(log, c):
    """The time the cell's cycles were not run in the second before its robot link first stopped (ms: the gaps
    between its trace's rows beyond one period, a row every `trace_every` cycles) and why it stopped; (None,
    None) if the link never stopped."""
    stops = [e for e in events(log) if e["source"] == "robot" and e["event"] == "link_stopped"]
    if not stops:
        return None, None
    t_stop = stops[0]["t_s"]
    t = [float(r["t_s"]) for r in trace(log) if t_stop - 1.0 <= float(r["t_s"]) <= t_stop]
    rows_apart_s = c.get("trace_every", 1) / c["rate_hz"]
    return sum(max(0.0, b - a - rows_apart_s) for a, b in zip(t, t[1:])) * 1e3, stops[0]["detail"]


def run(case_dir, link, world_s, cell_s, world_args=(), **kw):
    """run_once; a run in which the robot link stopped without a robot fault of the world's, just after the host
    stalled the cell's RT thread (HOST_STALL_MS), is run once more. The first run's logs stay in CASE_DIR-host-stall
    and the rerun says why, with the figures; a drop without such a stall is the test's failure."""
    r = run_once(case_dir, link, world_s, cell_s, world_args, **kw)
    robot_fault = any(a in world_args for a in ("--robot-silent", "--robot-lossy"))
    stall, why = (None, None) if robot_fault else stall_before_drop_ms(r[3], r[1])
    if stall is None or stall < HOST_STALL_MS:
        return r
    fri = r[2].get("fri", {})
    first = case_dir + "-host-stall"
    subprocess.run(["rm", "-rf", first])
    os.rename(case_dir, first)
    print("rerun the host stalled the cell's RT thread for %.1f ms in all in the second before the robot link stopped "
          "(%s; the world: %s drops, its longest run of missed answers %s, woken %s ms late at most): run once more, "
          "the first run's logs in %s" % (stall, why, fri.get("drops"), fri.get("max_missed_run"),
                                          fri.get("max_wake_late_ms"), first))
    return run_once(case_dir, link, world_s, cell_s, world_args, **kw)


def run_once(case_dir, link, world_s, cell_s, world_args=(), cell_args=(), at_laser=None, signal_after=None, acks=(),
             tracker=False, calibrate_at=None, suit=None, operator_fifo=False, scenario=None, sig=signal.SIGTERM,
             board=None, world_rt=True):
    """Starts the world, then the cell against its ports; returns (cell rc, cell summary, world summary, cell dir)."""
    os.makedirs(case_dir, exist_ok=True)
    ports = os.path.join(case_dir, "ports.json")
    if os.path.exists(ports):
        os.remove(ports)  # a kept folder's last run (CELL_E2E_KEEP)
    # A port of this test's own for FRI (each case its own: ctest may run them side by side).
    fri_port = {"latency": 30258, "fri_laser": 30251, "no_sensor": 30252, "sigterm": 30253, "foreign": 30254, "ack": 30256,
                "link_lost": 30257, "fri_xbus": 30259, "faults_laser": 30260, "faults_robot": 30261, "bad_input": 30262,
                "soak": 30263}.get(CASE, 30255)
    if CASE == "soak" and int(os.environ.get("CELL_E2E_SECONDS", "60")) > 120:
        fri_port = 30264  # the documented hour may run beside the per-commit suite
    # The quality window: 500 answers (a real controller rates fewer). This
    # shared 2-core VM stalls a process for up to ~10 ms now and then, and a
    # 32-answer window then falls below GOOD and drops commanding; the drop
    # itself is the fault case's (issue "Safety inputs and faults").
    wa = ["--robot", "fri", "--framing", "crc32", "--rate", "1000", "--robot-port", str(fri_port),
          "--quality-window", "500"] if link == "fri" \
        else ["--robot", "kst", "--robot-port", "0"]
    scenario = scenario or ("config1-xy" if tracker else "config3")
    if tracker:
        wa.append("--tracker")
    if suit:
        wa += ["--suit", suit]
    # world_rt: the world under SCHED_FIFO 70 (one step below the cell's RT thread), as a robot controller is a
    # machine of its own that the cell PC's other work (here: the other tests) cannot stall; where chrt cannot do
    # it, as it is.
    rt = ["chrt", "-f", "70"] if world_rt and subprocess.run(["chrt", "-f", "70", "true"]).returncode == 0 else []
    world = subprocess.Popen([*rt, WORLD, "--scenario", scenario, *wa, "--ports-file", ports, "--duration", str(world_s),
                              "--out", os.path.join(case_dir, "world"), *world_args],
                             stderr=subprocess.PIPE, text=True)
    for _ in range(100):
        if os.path.exists(ports):
            break
        time.sleep(0.05)
    p = load(ports)
    laser = at_laser or "127.0.0.1:%d" % p["laser"]
    log = os.path.join(case_dir, "cell")
    board = board or ("e2e-c1-liberty-%s.yaml" % link if tracker else "e2e-c3-%s-%s.yaml" % (suit or "laser", link))
    sensor = ["--at", "imu=" + p["imu"]] if tracker else ["--at", "laser=" + laser]
    if at_laser == "board":  # the board's own address (127.0.0.1:2112), with nothing behind it
        sensor = []
    if suit == "xbus":
        sensor += ["--at", "imu=" + p["imu"]]
    cmd = [CELL, "--board", os.path.join(BOARDS, board), "--at", "robot=127.0.0.1:%d" % p["robot"], *sensor, "--log",
           log, *cell_args]
    lines = sorted([(t, "ack") for t in acks] + ([(calibrate_at, "calibrate")] if calibrate_at is not None else []))
    fifo = os.path.join(case_dir, "operator")
    if operator_fifo:  # the operator's lines through the pipe, as under systemd (no stdin)
        if os.path.exists(fifo):
            os.remove(fifo)
        cmd += ["--operator", fifo]
    if not lines or operator_fifo:
        cmd.append("--no-stdin")
    if cell_s is not None:
        cmd += ["--duration", str(cell_s)]
    stdin = subprocess.PIPE if lines and not operator_fifo else None
    cell = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdin=stdin, text=True)
    started = time.monotonic()
    for at, line in lines:  # the operator's words, at these times after the start
        time.sleep(max(0.0, started + at - time.monotonic()))
        if operator_fifo:
            with open(fifo, "w") as f:  # the cell made it at its start
                f.write(line + "\n")
        else:
            cell.stdin.write(line + "\n")
            cell.stdin.flush()
    if signal_after is not None:  # seconds after the cell's start; its CLOCK_MONOTONIC time kept for the fault's timing
        time.sleep(max(0.0, started + signal_after - time.monotonic()))
        with open(os.path.join(case_dir, "signal.json"), "w") as f:
            json.dump({"signal": signal.Signals(sig).name, "t_ns": time.monotonic_ns()}, f)
        cell.send_signal(sig)
    try:
        _, err = cell.communicate(timeout=cell_s + 20 if cell_s else 60)
    except subprocess.TimeoutExpired:
        cell.kill()
        _, err = cell.communicate()
    sys.stderr.write(err)
    world.send_signal(signal.SIGTERM)
    _, werr = world.communicate(timeout=30)
    sys.stderr.write(werr)
    return cell.returncode, load(os.path.join(log, "summary.json")), load(os.path.join(case_dir, "world", "summary.json")), log


def events(log):
    with open(os.path.join(log, "events.jsonl")) as f:
        return [json.loads(line) for line in f]


def trace(log):
    with open(os.path.join(log, "trace.csv")) as f:
        rows = f.read().splitlines()
    head = rows[0].split(",")
    return [dict(zip(head, r.split(","))) for r in rows[1:]]


def calibrated_on_the_word(log, detail):
    """The worn sensor calibrated once, on the operator's line (its log
    detail holding `detail`), and the robot moved only after it."""
    cal = [e for e in events(log) if e["source"] == "imu" and e["event"] == "calibrated"]
    check(len(cal) == 1 and detail in cal[0]["detail"], "calibrated once, on the word (%s)" % cal)
    first_move = next((float(r["t_s"]) for r in trace(log) if any(abs(float(r["qd%d_cmd_radps" % i])) > 1e-4
                                                                   for i in range(1, 8))), 1e9)
    check(bool(cal) and first_move >= cal[0]["t_s"], "no motion before the calibration (first at %.3f s)" % first_move)


def common(rc, c, w, log, rc_expected=0):
    check(rc == rc_expected, "cell exit %d (expected %d)" % (rc, rc_expected))
    check(c["rt_allocations"] == 0, "0 allocations on the RT thread (%d)" % c["rt_allocations"])
    r = c["records"]
    check(r["trace_dropped"] == 0 and r["events_dropped"] == 0 and r["scene_dropped"] == 0, "no record dropped: %s" % r)
    every = c.get("trace_every", 1)
    check(r["trace_rows"] == c["cycles"] // every, "a trace row per %d cycles (%d rows, %d cycles)" % (
        every, r["trace_rows"], c["cycles"]))
    check(len(trace(log)) == r["trace_rows"], "trace.csv holds them all")
    check(w["periods_below_d_cr"] == 0 and not w["contact"],
          "the world: 0 periods below d_cr, no contact (%d, closest %.3f m)" % (w["periods_below_d_cr"], w["min_distance_m"]))
    if "fri" in w:
        check(w["fri"]["refused"] == 0, "the controller refused no command (%d)" % w["fri"]["refused"])
    check(c["robot"]["commands_rejected"] == 0, "the link refused no command")


with tempfile.TemporaryDirectory(prefix="cell-e2e-") as tmp:
    tmp = os.environ.get("CELL_E2E_KEEP", tmp)
    d = os.path.join(tmp, CASE)
    if CASE in ("fri_laser", "kst_laser"):
        link = CASE.split("_")[0]
        rc, c, w, log = run(d, link, 19, 16)  # the door card completes in about 14.2 s
        common(rc, c, w, log)
        check(w["final_tcp_error_m"] < 0.005, "the task completed: the TCP %.4f m from the path's end" % w["final_tcp_error_m"])
        check(c["end"] == "ended as asked", "ended as asked (%s)" % c["end"])
        ev = events(log)
        check(any(e["event"] == "people" for e in ev), "the laser person was seen")
        check(c["robot"]["link_losses"] == 0, "the robot link held")
        # The simulation's tools read a cell's log: the replay page draws its capsules.
        replay = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "boards", "sim", "replay.py")
        rp = subprocess.run(["/usr/bin/python3", replay, log], capture_output=True, text=True)
        page = os.path.join(log, "replay.html")
        check(rp.returncode == 0 and os.path.exists(page) and "no capsules" not in open(page).read(),
              "sidestep-replay draws the cell's log with its capsules (%s)" % rp.stderr.strip()[-200:])
        lat = c["latency"]["turnaround"]
        s2c = c["latency"]["sensor_to_command"]
        print("figure %s: turnaround p50 %.3f ms, p99 %.3f ms, max %.3f ms; scan in to its first command p50 %.3f ms, "
              "p99 %.3f ms, max %.3f ms; cycle interval p99 %.3f ms, max %.3f ms; %d cycles, %d overruns; closest %.3f m"
              % (CASE, lat["p50_ms"], lat["p99_ms"], lat["max_ms"], s2c["p50_ms"], s2c["p99_ms"], s2c["max_ms"],
                 c["latency"]["cycle_interval"]["p99_ms"], c["latency"]["cycle_interval"]["max_ms"], c["cycles"],
                 c["overruns"], w["min_distance_m"]))
        check(s2c["samples"] > 100, "every scan reached a command (%d)" % s2c["samples"])
    elif CASE == "kst_liberty":
        # config1-xy's cell, the person wearing the Liberty on a pty: calibrated on the operator's word.
        rc, c, w, log = run(d, "kst", 13, 10, tracker=True, calibrate_at=1.0)
        common(rc, c, w, log)
        check(w["final_tcp_error_m"] < 0.005, "the task completed: the TCP %.4f m from the path's end" % w["final_tcp_error_m"])
        calibrated_on_the_word(log, "ok")
        check(c["person_source"]["missed"] == 0, "no Liberty record missed (%d)" % c["person_source"]["missed"])
        print("figure kst_liberty: %d cycles, closest %.3f m (the world's), %d tracker samples" % (
            c["cycles"], w["min_distance_m"], c["person_source"]["samples"]))
    elif CASE == "fri_xbus":
        rc, c, w, log = run(d, CASE.split("_")[0], 22, 19, suit="xbus", calibrate_at=1.0)
        common(rc, c, w, log)
        check(w["final_tcp_error_m"] < 0.005, "the task completed: the TCP %.4f m from the path's end" % w["final_tcp_error_m"])
        ev = events(log)
        calibrated_on_the_word(log, "ok, 5 sensors")
        ps = c["person_source"]
        check(c["human_source"] == "sensors" and ps["link"] == "xbus", "the suit on the laser's base")
        check(ps["base_updates"] > 100, "the laser placed the wearer (%d bases)" % ps["base_updates"])
        check(ps["missed"] == 0 and ps["checksum_errors"] == 0, "no MTi sample missed or corrupt (%d, %d)" % (
            ps["missed"], ps["checksum_errors"]))
        check(any(e["event"] == "people" for e in ev), "the suit reported the person")
        print("figure %s: %d cycles, closest %.3f m (the world's), %.3f m (the cell's), %d IMU samples, %d bases"
              % (CASE, c["cycles"], w["min_distance_m"], c["min_distance_m"], ps["samples"], ps["base_updates"]))
    elif CASE == "kst_bystander":
        # Two people: the wearer of the suit reaches in from the side while a
        # bystander, seen by the laser only, walks past in front.
        rc, c, w, log = run(d, "kst", 26, 23, suit="xbus", calibrate_at=1.0, scenario="two-coworkers")
        common(rc, c, w, log)
        check(w["final_tcp_error_m"] < 0.005, "the task completed: the TCP %.4f m from the path's end" % w["final_tcp_error_m"])
        with open(os.path.join(log, "capsules.csv")) as f:
            bodies = {line.split(",")[1] for line in f.read().splitlines()[1:]}
        people = sorted(b for b in bodies if b.startswith("person"))
        check("person1000001" in people and len(people) >= 3,
              "the wearer from the suit and the laser's people, each a body (%s)" % people)
        print("figure kst_bystander: %d cycles, closest %.3f m (the world's, either person), %s" % (
            c["cycles"], w["min_distance_m"], c["stop_reasons"]))
    elif CASE == "no_sensor":
        # The board's own laser address, 127.0.0.1:2112: nobody listens there
        # (the world's scanner emulator listens on a port of its own).
        probe = socket.socket()
        free = probe.connect_ex(("127.0.0.1", 2112)) != 0
        probe.close()
        check(free, "nothing listens on the board's laser address, 127.0.0.1:2112")
        rc, c, w, log = run(d, "fri", 8, 5, at_laser="board")
        common(rc, c, w, log)
        check(w["max_joint_excursion_rad"] < 1e-6,
              "the robot never left its measured position (%.2e rad)" % w["max_joint_excursion_rad"])
        # Every monitoring message that reached the cell was answered, and (but for a stall of this shared VM now
        # and then) before the controller's next period: the refused connect never held up the real-time loop.
        # (Not its cycle count in 5 s: under the other tests' load the cell's start took half a second of it.)
        f = w["fri"]
        unanswered = c["fri"]["monitoring"] - f["answers_on_time"] - f["late"]  # the last, at the end: 1
        check(0 <= unanswered <= 1 and f["answers_on_time"] > 4000
              and f["late"] * 50 <= f["answers_on_time"],
              "the cell answered the controller every cycle (%d messages in, %d answers on time, %d late)" % (
                  c["fri"]["monitoring"], f["answers_on_time"], f["late"]))
        ev = events(log)
        check(any(e["source"] == "laser" and e["event"] == "connect failed" for e in ev), "the log: the laser's connect failed")
        check(any(e["event"] == "stop" and e["detail"] == "awaiting_inputs" for e in ev), "the log: the cell awaits its inputs")
        check(set(c["stop_reasons"]) <= {"awaiting_inputs", "no_sensor_data", "requested"},
              "it never ran (%s)" % c["stop_reasons"])
    elif CASE == "bad_input":
        # Bad datagrams on the FRI port every 5 ms: from the controller's own address and port and from another
        # port of it (random bytes; a right 2.7 length and CRC around random content), and from 127.0.0.2.
        # (from 127.0.0.2 every 10 ms for the whole run: the cell's count may miss the world's last few)
        rc, c, w, log = run(d, "fri", 9, 6, world_args=["--fri-junk", "1.0", "5.0", "--foreign-every-ms", "10"])
        check(w["foreign_sent"] > 200 and c["foreign_datagrams"] >= 300, "the datagrams from 127.0.0.2 (%d sent, %d "
              "dropped and counted with the others)" % (w["foreign_sent"], c["foreign_datagrams"]))
        common(rc, c, w, log)
        j, fr = w["fri_junk"], c["fri"]
        check(j["own_port"] > 300 and j["other_port"] > 300 and j["framed"] > 300, "the world sent them (%s)" % j)
        check(fr["decode_errors"] == j["own_port"], "every bad datagram from the controller's port refused and "
              "counted (%d of %d; %d with a right CRC)" % (fr["decode_errors"], j["own_port"], j["framed"]))
        check(j["other_port"] + w["foreign_sent"] - 400 <= c["foreign_datagrams"] <= j["other_port"] + w["foreign_sent"],
              "every datagram from another port or address dropped and counted (%d of %d)" % (
                  c["foreign_datagrams"], j["other_port"] + w["foreign_sent"]))
        check(c["robot"]["link_losses"] == 0 and c["end"] == "ended as asked", "the link held (%s)" % c["end"])
        check(w["fri"]["max_step_ratio"] <= STEP_RATIO_REFUSED, "no step beyond the speed limit (%.12f)" % w["fri"]["max_step_ratio"])
        check(fr["position_clamped"] == 0 and fr["step_clamped"] == 0, "nothing the cell sent needed clamping")
        print("figure bad_input: %d bad datagrams (%d random bytes, %d a right 2.7 length and CRC around random "
              "content), %d from the controller's port and %d from another port, and %d from 127.0.0.2: each refused "
              "and counted; %d cycles" % (j["own_port"] + j["other_port"], j["random"], j["framed"], j["own_port"],
                                          j["other_port"], w["foreign_sent"], c["cycles"]))
    elif CASE == "ack":
        rc, c, w, log = run(d, "fri", 12, 9, world_args=["--laser-silent", "2.0", "4.5"], acks=(3.9, 6.5))
        common(rc, c, w, log)
        ev = events(log)
        acks = [e for e in ev if e["source"] == "operator" and e["event"] == "ack"]
        check(len(acks) == 2 and acks[0]["detail"] in ("inputs_stale", "cause_present") and acks[1]["detail"] == "restarted",
              "the first ack (stale data) refused, the second restarted (%s)" % [a["detail"] for a in acks])
        stops = [e for e in ev if e["event"] == "stop" and e["detail"] in ("person_lost", "no_sensor_data")]
        check(len(stops) >= 1, "the stale scanner stopped the cell (%s)" % [e["detail"] for e in ev if e["event"] == "stop"])
        rows = trace(log)
        t_ack = acks[1]["t_s"] if len(acks) == 2 else 1e9
        moving = lambda r: any(abs(float(r["qd%d_cmd_radps" % i])) > 1e-4 for i in range(1, 8))
        # (the trace has microseconds: the ack's own cycle, already moving, is left out by the margin)
        held = [r for r in rows if stops and stops[0]["t_s"] + 0.5 <= float(r["t_s"]) < t_ack - 0.01]
        check(len(held) > 1000 and not any(moving(r) for r in held),
              "at rest from the stop to the ack, the scans back meanwhile (%d cycles, %d moving)" % (
                  len(held), sum(moving(r) for r in held)))
        check(any(moving(r) for r in rows if float(r["t_s"]) > t_ack + 0.1), "moving again after the ack")
        after = [float(r["override"]) for r in rows if float(r["t_s"]) >= t_ack]
        check(all(b - a <= 0.006 for a, b in zip(after, after[1:])), "the speed comes back on the ramp, never a step")
    elif CASE == "faults_laser":
        # World seconds: the cell starts about 0.2 s after the world, the robot moves from about 0.5 s.
        # Each fault outlasts the person policy's 1 s for a person it knows (shorter ones it rides out, inflated).
        rc, c, w, log = run(d, "fri", 21, None, world_args=["--laser-silent", "2.0", "3.6", "--laser-drop", "6.0", "7.6",
                                                             "--laser-garbage", "11.0", "12.6"],
                            acks=(4.5, 9.5, 14.0), signal_after=16.5, sig=signal.SIGINT)
        common(rc, c, w, log)
        check(c["end"] == "ended as asked", "SIGINT ended the run as asked (%s)" % c["end"])
        check(w["laser"]["drops"] == 1 and w["laser"]["garbled"] > 5, "the scanner dropped the cell once and sent "
              "garbled telegrams (%s)" % w["laser"])
    elif CASE == "faults_robot":
        # The link lost (the controller silent, then its commanding dropped and re-armed), its quality falling
        # (late and lost datagrams until the controller drops commanding), each restarted by an `ack` through the
        # operator's pipe (as under systemd), then SIGTERM mid-motion.
        rc, c, w, log = run(d, "fri", 20, None, world_args=["--robot-silent", "2.0", "2.4", "--robot-lossy", "7.0", "9.0",
                                                             "--rearm-after", "0.5"],
                            acks=(4.5, 11.5), operator_fifo=True, signal_after=15.0, sig=signal.SIGTERM)
        common(rc, c, w, log)
        ev = events(log)
        lost = [e for e in ev if e["source"] == "robot" and e["event"] == "link_stopped"]
        up = [e for e in ev if e["source"] == "robot" and e["event"] == "commanding"]
        check(len(lost) == 2 and len(up) == 3, "each loss logged once, the link up again after each ack (%d, %d)" % (
            len(lost), len(up)))
        check(c["robot"]["link_losses"] == 2 and c["robot"]["restarts"] == 2 and c["robot"]["epochs"] == 3,
              "two losses, two restarts, a new command epoch each (%s)" % c["robot"])
        check(c["robot"]["stale_targets"] == 0, "no stale target was sent")
        check(w["fri"]["drops"] >= 1, "the controller dropped commanding (%d)" % w["fri"]["drops"])
        check(w["fri"]["max_step_ratio"] <= STEP_RATIO_REFUSED, "no step beyond the speed limit, across the re-entries (%.12f)"
              % w["fri"]["max_step_ratio"])
        rows = trace(log)
        moving = lambda r: any(abs(float(r["qd%d_cmd_radps" % i])) > 1e-4 for i in range(1, 8))
        for k, u in enumerate(up[1:]):
            after = [float(r["override"]) for r in rows if u["t_s"] <= float(r["t_s"]) < u["t_s"] + 1.0]
            check(bool(after) and after[0] <= 0.006 and all(b - a <= 0.006 for a, b in zip(after, after[1:])),
                  "restart %d from rest, on the ramp (first override %s)" % (k + 1, after[:1]))
            check(any(moving(r) for r in rows if u["t_s"] + 0.1 < float(r["t_s"]) < u["t_s"] + 2.0),
                  "moving again after restart %d" % (k + 1))
        # SIGTERM: the ramp, the robot at rest, exit 0, the log complete.
        last = rows[-1]
        check(float(last["override"]) == 0.0 and not moving(last), "the last cycle commands rest (override %s)"
              % last["override"])
        check(w["final_joint_speed_radps"] < 1e-3, "the robot at rest at the end (%.2e rad/s)" % w["final_joint_speed_radps"])
        check(ev[-1]["event"] == "end" and c["end"] == "ended as asked", "the log ends with the end (%s)" % c["end"])
        check(c["stop_reasons"].get("requested", 0) >= 200, "the ramp took its 0.2 s (%s)" % c["stop_reasons"])
    elif CASE == "faults_suit":
        # config3's door card over KST with the board's sensors as the paper has them: the laser gives the base,
        # five Xsens MTis on ptys the posture (the Tech-IMUs on CAN run in the qemu VM), calibrated on the
        # operator's word; one MTi silent, then another corrupt, each past the person timeout, each followed by
        # an `ack`; the task still completes. It does so about 21.6 s into the cell's run when nothing is
        # late; 29 s leave room for a loaded machine (a run that reached the clip insertion 1 s late, then
        # waited 2.5 s for the TCP to catch up with the goal over the KST link, ended 79 mm short at 23 s).
        rc, c, w, log = run(d, "kst", 32, 29, suit="xbus", calibrate_at=1.0,
                            world_args=["--imu-silent", "4", "5.0", "6.6", "--imu-corrupt", "1", "9.0", "10.6"],
                            acks=(7.8, 11.8))
        common(rc, c, w, log)
        check(w["final_tcp_error_m"] < 0.005, "the task completed: the TCP %.4f m from the path's end" % w["final_tcp_error_m"])
        calibrated_on_the_word(log, "ok, 5 sensors")
        ps = c["person_source"]
        check(c["human_source"] == "sensors" and ps["link"] == "xbus", "the suit on the laser's base")
        check(ps["base_updates"] > 100, "the laser placed the wearer (%d bases)" % ps["base_updates"])
        check(c["stop_reasons"].get("sensor_lost", 0) > 0, "a worn sensor lost past the timeout stopped the cell (%s)"
              % c["stop_reasons"])
        check(ps["checksum_errors"] > 10, "the corrupt MTi's checksums were refused and counted (%d)"
              % ps["checksum_errors"])
        print("figure faults_suit: %d cycles, closest %.3f m (the world's), %.3f m (the cell's), %d IMU samples, %d "
              "bases, %d checksum errors" % (c["cycles"], w["min_distance_m"], c["min_distance_m"], ps["samples"],
                                             ps["base_updates"], ps["checksum_errors"]))
    elif CASE == "soak":
        secs = int(os.environ.get("CELL_E2E_SECONDS", "60"))
        every = 1 if secs <= 120 else 100  # an hour at 1 kHz: every 100th cycle in trace.csv
        rc, c, w, log = run(d, "fri", secs + 5, secs, world_args=["--person-period", "12"],
                            cell_args=["--repeat", "--trace-every", str(every)], board="soak-c3-laser-fri.yaml")
        common(rc, c, w, log)
        check(c["end"] == "ended as asked", "ended as asked (%s)" % c["end"])
        check(c["robot"]["link_losses"] == 0, "the robot link held for the whole run")
        check(c["task_cycles"] >= secs // 30, "the task ran again and again (%d cycles of the path)" % c["task_cycles"])
        # The person came and went: the cell's d_min fell below 0.4 m and rose above 0.8 m again, every 12 s.
        arrivals, near = 0, False
        for r in trace(log):
            dm = float(r["d_min_m"])
            if not near and dm < 0.4:
                near, arrivals = True, arrivals + 1
            elif near and dm > 0.8:
                near = False
        check(arrivals >= secs // 12 - 1, "the person came and went (%d arrivals)" % arrivals)
        with open(os.path.join(log, "memory.csv")) as f:
            mem = [tuple(map(float, line.split(","))) for line in f.read().splitlines()[1:]]
        warm = min(60.0, secs / 3.0)
        after = [kb for t, kb in mem if t >= warm]
        at_warm = after[0] if after else -1
        growth = max(after) - at_warm if after else -1
        check(bool(after) and growth <= 256, "resident memory flat after %.0f s: %.0f kB, at most +%.0f kB after" % (
            warm, at_warm, growth))
        with open(os.path.join(log, "latency_histogram.csv")) as f:
            hist_rows = f.read().splitlines()
        check(len(hist_rows) > 3, "the whole run's latency histogram (%d bins)" % (len(hist_rows) - 2))
        lat = c["latency"]
        print("figure soak %d s: %d cycles, %d overruns, %d task cycles, %d arrivals; turnaround p50 %.3f p99 %.3f "
              "p99.9 %.3f max %.3f ms; wake jitter p50 %.3f p99 %.3f p99.9 %.3f max %.3f ms; scan to command p99 %.3f "
              "max %.3f ms; RSS %.0f kB at %.0f s, +%.0f kB after; closest %.3f m (the world's)"
              % (secs, c["cycles"], c["overruns"], c["task_cycles"], arrivals, lat["turnaround"]["p50_ms"],
                 lat["turnaround"]["p99_ms"], lat["turnaround"]["p99_9_ms"], lat["turnaround"]["max_ms"],
                 lat["wake_jitter"]["p50_ms"], lat["wake_jitter"]["p99_ms"], lat["wake_jitter"]["p99_9_ms"],
                 lat["wake_jitter"]["max_ms"], lat["sensor_to_command"]["p99_ms"], lat["sensor_to_command"]["max_ms"],
                 at_warm, warm, growth, w["min_distance_m"]))
    elif CASE == "latency":
        # Not a ctest: the latency figure (docs/performance.md). The FRI run
        # at 1 kHz for CELL_E2E_SECONDS (default 30), cyclictest beside it
        # in the same run (SCHED_FIFO 79, one below the cell's RT thread).
        secs = int(os.environ.get("CELL_E2E_SECONDS", "30"))
        os.makedirs(d, exist_ok=True)
        ct_out = os.path.join(d, "cyclictest.txt")
        with open(ct_out, "w") as f:
            ct = subprocess.Popen(["cyclictest", "-q", "-m", "-p", "79", "-i", "1000", "-h", "2000",
                                   "-D", "%ds" % (secs + 2)], stdout=f, stderr=subprocess.STDOUT)
            rc, c, w, log = run(d, "fri", secs + 3, secs)
            ct.wait(timeout=secs + 30)
        common(rc, c, w, log)
        hist, total = {}, 0
        for line in open(ct_out):
            parts = line.split()
            if len(parts) >= 2 and parts[0].isdigit() and parts[1].isdigit() and not line.startswith("#"):
                hist[int(parts[0])] = int(parts[1])
                total += int(parts[1])
        def pct(p):
            seen = 0
            for us in sorted(hist):
                seen += hist[us]
                if seen >= p * total:
                    return us
            return -1
        mx = max((us for us, n in hist.items() if n), default=-1)
        lat = c["latency"]
        print("figure latency (%d s, FRI 1 kHz): turnaround p50/p99/max %.3f/%.3f/%.3f ms; scan to command "
              "p50/p99/max %.3f/%.3f/%.3f ms; the RT thread's wake-up jitter p50/p99/max %.3f/%.3f/%.3f ms; "
              "cyclictest beside it (%d samples) p50/p99/max %d/%d/%d us; %d cycles, %d overruns"
              % (secs, lat["turnaround"]["p50_ms"], lat["turnaround"]["p99_ms"], lat["turnaround"]["max_ms"],
                 lat["sensor_to_command"]["p50_ms"], lat["sensor_to_command"]["p99_ms"],
                 lat["sensor_to_command"]["max_ms"], lat["wake_jitter"]["p50_ms"], lat["wake_jitter"]["p99_ms"],
                 lat["wake_jitter"]["max_ms"], total, pct(0.5), pct(0.99), mx, c["cycles"], c["overruns"]))
        check(total > 1000, "cyclictest ran beside the cell (%d samples)" % total)
    else:
        check(False, "unknown case " + CASE)

print("cell e2e %s: %s" % (CASE, "passed" if not failures else "%d failures" % len(failures)))
sys.exit(1 if failures else 0)
