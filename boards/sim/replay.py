#!/usr/bin/env python3
"""sidestep-replay: writes DIR/replay.html, a 3D replay of the run in DIR.

DIR holds a trace: trace.csv (one row per control cycle), and, where the
run wrote them, capsules.csv (each cycle's robot and people capsules),
nominal_path.csv, scene.json (the floor) and summary.json. A directory
with only trace.csv (a cell's log) gives a page with the TCP path, the
closest pair and the plots, and no capsules. The page is one file: three.js
(Debian's libjs-three) and the page's own script are inlined, so it opens
from the file system with no network.

Usage: sidestep-replay DIR [--out FILE] [--max-frames N]
Exit status: 0 written, 1 no trace in DIR or three.js not found.
"""

import argparse
import csv
import json
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
THREE_DIRS = [os.environ.get("SIDESTEP_THREE_DIR", ""), "/usr/share/javascript/three"]


def find_three():
    for d in THREE_DIRS:
        core = os.path.join(d, "build", "three.min.js")
        orbit = os.path.join(d, "examples", "js", "controls", "OrbitControls.js")
        if d and os.path.exists(core) and os.path.exists(orbit):
            return core, orbit
    return None, None


def number(text):
    try:
        v = float(text)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def point(row, prefix):
    p = [number(row.get(f"{prefix}_{c}_m")) for c in "xyz"]
    return None if any(v is None for v in p) else p


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def load(run_dir, max_frames):
    rows = read_rows(os.path.join(run_dir, "trace.csv"))
    if not rows:
        raise ValueError("trace.csv has no rows")
    step = max(1, math.ceil(len(rows) / max_frames))
    d_min = [number(r.get("d_min_m")) for r in rows]
    valid = [i for i, v in enumerate(d_min) if v is not None and v >= 0]
    closest = min(valid, key=lambda i: d_min[i]) if valid else 0
    keep = sorted(set(range(0, len(rows), step)) | {closest, len(rows) - 1})
    times = [number(rows[i]["t_s"]) for i in keep]

    # Capsules by time: the trace's rows and capsules.csv share t_s exactly.
    robot = [[] for _ in keep]
    people = [[] for _ in keep]
    caps_path = os.path.join(run_dir, "capsules.csv")
    if os.path.exists(caps_path):
        where = {rows[i]["t_s"]: k for k, i in enumerate(keep)}
        with open(caps_path, newline="") as f:
            for c in csv.DictReader(f):
                k = where.get(c["t_s"])
                if k is None:
                    continue
                cap = [number(c[x]) for x in ("ax_m", "ay_m", "az_m", "bx_m", "by_m", "bz_m", "radius_m")]
                if any(v is None for v in cap):
                    continue
                (robot if c["body"] == "robot" else people)[k].append([round(v, 5) for v in cap])

    nominal = []
    nom_path = os.path.join(run_dir, "nominal_path.csv")
    if os.path.exists(nom_path):
        nominal = [[float(r["x_m"]), float(r["y_m"]), float(r["z_m"])] for r in read_rows(nom_path)]
    scene = {}
    if os.path.exists(os.path.join(run_dir, "scene.json")):
        with open(os.path.join(run_dir, "scene.json")) as f:
            scene = json.load(f)
    summary = {}
    if os.path.exists(os.path.join(run_dir, "summary.json")):
        with open(os.path.join(run_dir, "summary.json")) as f:
            summary = json.load(f)
    defaults = {"scenario": os.path.basename(os.path.abspath(run_dir)), "strategy": "?", "rate_hz": 0,
                "human_source": "?", "passed": False, "min_distance_m": d_min[closest] or 0.0,
                "critical_distance_m": 0.0, "steps_below_critical": 0}
    summary = {k: v if summary.get(k) is None else summary[k] for k, v in defaults.items()}

    def rnd(v, nd=4):
        return None if v is None else round(v, nd)

    def col(name, nd=4):
        return [rnd(number(rows[i].get(name)), nd) for i in keep]

    def pts(prefix):
        out = []
        for i in keep:
            p = point(rows[i], prefix)
            out.append(None if p is None else [round(v, 5) for v in p])
        return out

    ee = pts("ee")
    return {
        "t": [rnd(t, 4) for t in times],
        "ee": [p if p is not None else [0, 0, 0] for p in ee],
        "goal": [p if p is not None else [0, 0, 0] for p in pts("goal")],
        "robot_point": pts("robot_point"),
        "human_point": pts("human_point"),
        "d_min": col("d_min_m"),
        "d_cr": col("d_cr_eff_m"),
        "ee_speed": [v if v is not None else 0.0 for v in col("ee_speed_mps")],
        "mode": [rows[i].get("mode", "") for i in keep],
        "supervisor": [rows[i].get("supervisor", "") for i in keep],
        "robot": robot,
        "people": people,
        "nominal": nominal,
        "floor_z_m": scene.get("floor_z_m"),
        "closest_index": keep.index(closest),
        "summary": summary,
        "frames_in_trace": len(rows),
    }


PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>sidestep replay: {title}</title>
<style>
body {{ margin: 0; font: 13px sans-serif; color: #222; background: #fff; }}
#title {{ padding: 6px 10px; font-weight: bold; }}
#main {{ display: flex; gap: 8px; padding: 0 8px; }}
#view {{ flex: none; width: 760px; height: 560px; border: 1px solid #ccc; }}
#side {{ display: flex; flex-direction: column; align-items: flex-start; gap: 6px; }}
#state td:first-child {{ color: #666; padding-right: 8px; }}
.alarm {{ color: #d7191c; font-weight: bold; }}
#controls {{ padding: 6px 8px; display: flex; gap: 8px; align-items: center; }}
#scrub {{ width: 560px; }}
#status {{ color: #d7191c; padding: 0 10px; }}
</style></head><body>
<div id="title"></div>
<div id="status"></div>
<div id="controls">
<button id="play">Play</button>
<label>speed <select id="rate"><option>0.25</option><option>0.5</option><option selected>1</option>
<option>2</option><option>4</option></select></label>
<input id="scrub" type="range" min="0" max="0" step="1" value="0">
<button id="closest">Closest approach</button>
</div>
<div id="main">
<div id="view"></div>
<div id="side">
<table id="state">
<tr><td>t</td><td id="t"></td></tr>
<tr><td>mode</td><td id="mode"></td></tr>
<tr><td>supervisor</td><td id="supervisor"></td></tr>
<tr><td>d_min</td><td id="dmin"></td></tr>
<tr><td>d_cr (effective)</td><td id="dcr"></td></tr>
<tr><td>TCP speed</td><td id="speed"></td></tr>
</table>
<canvas id="plot-dmin" width="420" height="200"></canvas>
<canvas id="plot-speed" width="420" height="200"></canvas>
<div>robot: orange; people: blue; closest pair: red below d_cr, amber within 0.1 m of it, green beyond;
nominal path grey, TCP path green, goal point purple. Drag to orbit, wheel to zoom.
{frames_note}</div>
</div></div>
<script>{three}</script>
<script>{orbit}</script>
<script>const REPLAY = {data};</script>
<script>{app}</script>
</body></html>
"""


def write_page(run_dir, out, max_frames):
    three, orbit = find_three()
    if three is None:
        print("sidestep-replay: three.js not found (Debian's libjs-three: /usr/share/javascript/three)", file=sys.stderr)
        return 1
    if not os.path.exists(os.path.join(run_dir, "trace.csv")):
        print(f"sidestep-replay: no trace.csv in {run_dir}", file=sys.stderr)
        return 1
    try:
        data = load(run_dir, max_frames)
    except (ValueError, KeyError) as e:
        print(f"sidestep-replay: {run_dir}/trace.csv: {e}", file=sys.stderr)
        return 1
    with open(three) as f:
        three_js = f.read()
    with open(orbit) as f:
        orbit_js = f.read()
    with open(os.path.join(HERE, "replay", "replay.js")) as f:
        app_js = f.read()
    note = ""
    if data["frames_in_trace"] > len(data["t"]):
        note = f"Shown: {len(data['t'])} of the trace's {data['frames_in_trace']} cycles (the closest approach among them)."
    if not any(data["robot"]):
        note += " This trace has no capsules.csv: no capsules are drawn."
    html = PAGE.format(title=data["summary"]["scenario"], three=three_js, orbit=orbit_js, app=app_js,
                       data=json.dumps(data, separators=(",", ":")).replace("</", "<\\/"), frames_note=note)
    with open(out, "w") as f:
        f.write(html)
    return 0


def main():
    ap = argparse.ArgumentParser(description="sidestep-replay: a 3D replay page of a run directory")
    ap.add_argument("dir", help="a directory with trace.csv (a simulation's --out, a campaign's replay, a cell's log)")
    ap.add_argument("--out", help="the page to write (default DIR/replay.html)")
    ap.add_argument("--max-frames", type=int, default=2500, help="at most this many cycles in the page")
    a = ap.parse_args()
    out = a.out or os.path.join(a.dir, "replay.html")
    code = write_page(a.dir, out, max(2, a.max_frames))
    if code == 0:
        print(f"sidestep-replay: {out}")
    return code


if __name__ == "__main__":
    sys.exit(main())
