#!/usr/bin/env python3
"""Writes DIR/campaign.html, the summary page of a campaign in DIR.

It reads campaign.json and campaign_runs.json (sidestep-sim --runs N --out
DIR) and shows the distributions of the closest approach and of the time
penalty, avoid against stop, and a table of the runs, each linked to its
replay page DIR/replay-K/replay.html with the command that writes it (a
run's replay is made on demand: sidestep-sim ... --replay K). The page is
one file with no external resources.

Usage: campaign_page.py DIR
Exit status: 0 written, 1 no campaign in DIR.
"""

import html
import json
import os
import sys

PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>sidestep campaign: {title}</title>
<style>
body {{ font: 13px sans-serif; margin: 10px; color: #222; }}
table {{ border-collapse: collapse; }} td, th {{ border: 1px solid #ccc; padding: 2px 6px; text-align: right; }}
th {{ background: #eee; }} code {{ font-size: 11px; }} .bad {{ color: #d7191c; font-weight: bold; }}
canvas {{ border: 1px solid #ccc; margin-right: 10px; }}
</style></head><body>
<h3>{title}</h3>
<p>{headline}</p>
<canvas id="hist-distance" width="520" height="260"></canvas>
<canvas id="hist-penalty" width="520" height="260"></canvas>
<p>Blue: avoid (sidestep); red: stop (the industrial baseline). Each run's replay:
<code>{command}</code> (then follow its link).</p>
<table id="runs"><tr><th>run</th><th>people</th><th>closest avoid (m)</th><th>closest stop (m)</th>
<th>cycles below d_cr avoid / stop</th><th>done avoid (s)</th><th>done stop (s)</th><th>replay</th></tr>
{rows}
</table>
<script>const CAMPAIGN = {data};</script>
<script>
(function () {{
  "use strict";
  function hist(id, label, av, st) {{
    const c = document.getElementById(id).getContext("2d");
    const w = c.canvas.width, h = c.canvas.height, pad = 36, bins = 20;
    const all = av.concat(st);
    c.fillStyle = "#333";
    c.font = "12px sans-serif";
    c.fillText(label, pad, 14);
    if (all.length === 0) {{ c.fillText("no values", pad, h / 2); return; }}
    const lo = Math.min(...all), hi = Math.max(...all) > lo ? Math.max(...all) : lo + 1;
    const count = (v) => {{ const n = new Array(bins).fill(0);
      v.forEach((x) => n[Math.min(bins - 1, Math.floor(((x - lo) / (hi - lo)) * bins))]++); return n; }};
    const a = count(av), s = count(st), top = Math.max(1, ...a, ...s);
    const bw = (w - 2 * pad) / bins;
    [[a, "rgba(44,123,182,0.6)"], [s, "rgba(215,25,28,0.45)"]].forEach(([n, col]) => {{
      c.fillStyle = col;
      n.forEach((k, i) => {{ const bh = (k / top) * (h - 2 * pad); c.fillRect(pad + i * bw, h - pad - bh, bw - 1, bh); }});
    }});
    c.fillStyle = "#333";
    c.fillText(lo.toFixed(3), pad, h - pad + 14);
    c.fillText(hi.toFixed(3), w - pad - 30, h - pad + 14);
    c.fillText(String(top), 4, pad + 4);
  }}
  const runs = CAMPAIGN.runs;
  const pick = (k, f) => runs.map((r) => r[k][f]).filter((x) => x !== null && x >= 0);
  hist("hist-distance", "closest approach (m)", pick("avoid", "min_distance_m"), pick("stop", "min_distance_m"));
  const pen = (k) => runs.filter((r) => r[k].goal_reached && r[k].completion_time_s >= 0 && r.nominal_time_s !== undefined)
    .map((r) => r[k].completion_time_s - r.nominal_time_s);
  hist("hist-penalty", "time penalty over the nominal path (s), runs that finished", pen("avoid"), pen("stop"));
  window.sidestepCampaign = {{ ready: true, runs: runs.length }};
}})();
</script></body></html>
"""


def fmt(v, nd=3):
    return "—" if v is None or (isinstance(v, (int, float)) and v < 0) else f"{v:.{nd}f}"


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 1
    d = sys.argv[1]
    try:
        with open(os.path.join(d, "campaign.json")) as f:
            agg = json.load(f)
        with open(os.path.join(d, "campaign_runs.json")) as f:
            runs = json.load(f)
    except (OSError, ValueError) as e:
        print(f"campaign_page: no campaign in {d}: {e}", file=sys.stderr)
        return 1
    people = agg.get("people", [1, 1])
    command = (f"sidestep-sim --scenario {agg['base_scenario']} --runs {agg['runs']} --seed {agg['seed']} "
               f"--rate {agg['rate_hz']:g} --people {people[0]}-{people[1]} --replay K --out {d}/replay-K")
    rows = []
    for r in runs:
        a, s = r["avoid"], r["stop"]
        below = f"{a['steps_below_critical']} / {s['steps_below_critical']}"
        cls = ' class="bad"' if a["steps_below_critical"] > 0 else ""
        rows.append(f"<tr><td>{r['run']}</td><td>{r['people']}</td><td>{fmt(a['min_distance_m'])}</td>"
                    f"<td>{fmt(s['min_distance_m'])}</td><td{cls}>{below}</td>"
                    f"<td>{fmt(a['completion_time_s'], 2)}</td><td>{fmt(s['completion_time_s'], 2)}</td>"
                    f"<td><a href=\"replay-{r['run']}/replay.html\">replay {r['run']}</a></td></tr>")
    av, st = agg["avoid"], agg["stop"]
    headline = (f"{agg['runs']} runs, seed {agg['seed']}, {agg['rate_hz']:g} Hz, {people[0]}-{people[1]} people. "
                f"Avoid: {av['runs_below_critical']} runs below d_cr, {av['contacts']} contacts, completion "
                f"{100 * av['completion_rate']:.1f} %, time penalty p50 {fmt(av['time_penalty_s']['p50'], 2)} s. "
                f"Stop: {st['runs_below_critical']} runs below d_cr, {st['contacts']} contacts, completion "
                f"{100 * st['completion_rate']:.1f} %, time penalty p50 {fmt(st['time_penalty_s']['p50'], 2)} s.")
    page = PAGE.format(title=html.escape(f"{agg['base_scenario']}: campaign of {agg['runs']} runs"),
                       headline=html.escape(headline), command=html.escape(command),
                       rows="\n".join(rows),
                       data=json.dumps({"runs": runs}, separators=(",", ":")).replace("</", "<\\/"))
    out = os.path.join(d, "campaign.html")
    with open(out, "w") as f:
        f.write(page)
    print(f"campaign_page: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
