"""The timing of a fault from sidestep-cell's own log (events.jsonl,
trace.csv and summary.json's t0_monotonic_ns), against the moment the
world made it (its summary's CLOCK_MONOTONIC t_ns): shared by the host's
cell.fault.* cases (tests/cell_e2e.py) and the VM's (tests/vm/cell_vm_check.py).

  detected  the first log event at or after the fault that names it
  ramp      the first cycle at or after the detection whose stop reason is
            not none and whose override fell below the cycle before's (or 1)
  rest      the first cycle after the ramp with every commanded speed 0
  cycles    rest's cycle count after the ramp's (the budget's measure: the
            cycles' own times jitter by a millisecond or so)

Times are ms after the fault. The line each test prints:
  fault NAME: detected +X ms, ramp +Y ms, rest +Z ms
"""


def timing(t0_ns, fault_ns, events, rows, detects):
    """events: the cell's events (dicts), rows: the trace's rows (dicts of
    text), detects(event) -> bool. Returns a dict of the times (s after
    the cell's t0 and ms after the fault), or None where one is missing."""
    t_fault = (fault_ns - t0_ns) * 1e-9
    out = {"t_fault_s": t_fault, "event": None, "detected_s": None, "ramp_s": None, "rest_s": None,
           "detected_ms": None, "ramp_ms": None, "rest_ms": None, "cycles": None}
    ev = next((e for e in events if e["t_s"] >= t_fault - 1e-6 and detects(e)), None)
    if ev is None:
        return out
    out["event"] = ev
    out["detected_s"] = ev["t_s"]
    prev = 1.0
    ramp = None
    for r in rows:
        t = float(r["t_s"])
        o = float(r["override"])
        if t >= ev["t_s"] - 1e-6 and r["stop_reason"] != "none" and o < prev:
            ramp = t
            break
        prev = o if t < ev["t_s"] - 1e-6 else prev
    out["ramp_s"] = ramp
    out["cycles"] = None
    if ramp is not None:
        k0 = next(k for k, r in enumerate(rows) if float(r["t_s"]) == ramp)
        k1 = next((k for k in range(k0, len(rows)) if all(float(rows[k]["qd%d_cmd_radps" % i]) == 0.0
                                                          for i in range(1, 8))), None)
        if k1 is not None:
            out["rest_s"] = float(rows[k1]["t_s"])
            out["cycles"] = k1 - k0
    for k in ("detected", "ramp", "rest"):
        v = out[k + "_s"]
        out[k + "_ms"] = None if v is None else (v - t_fault) * 1e3
    return out


def at_rest_within(t, budget_s, period_s):
    """Rest came within the stopping budget: at most budget / period cycles after the ramp began."""
    return t["cycles"] is not None and t["cycles"] <= round(budget_s / period_s)


def line(name, t):
    f = lambda v: "?" if v is None else "%+.0f" % v
    return "fault %s: detected %s ms, ramp %s ms, rest %s ms" % (name, f(t["detected_ms"]), f(t["ramp_ms"]),
                                                                f(t["rest_ms"]))
