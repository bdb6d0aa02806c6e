#!/usr/bin/env bash
# The long campaigns of the safety acceptance (not per commit; CI runs the
# short ones through ctest): every shipped cell in CELLS (default its five
# scenarios "config1-y config1-z config1-xy config2 config3") with a random
# human, both strategies, for each repulsion in REPULSIONS (default
# "all_pairs", the shipped law; add closest_pair for the paper's; the stop
# baseline does not repel, its rows are the same for both),
#   25 Hz:   SEEDS_25 seeds x RUNS_25 runs   (default 10 x 1000 = 10 000 runs)
#   1 kHz:   SEEDS_1K seeds x RUNS_1K runs   (default 4 x 250 = 1000 runs)
# with PEOPLE people per run (default 1; "1-3": one to three, drawn per
# run; see sidestep-sim --people). SIDESTEP_SIM=path runs that binary
# instead of building one (boards/sim/run.sh).
# Every person starts beyond the robot's protective separation distance
# S_p(0) at their speed (the people_redrawn column counts the draws this
# rule refused). Prints one row per campaign, the totals per cell and
# rate, and the table of docs/scenarios.md ("Campaigns per cell", with the
# path-bound reference's penalty: the time the people's reach covered the
# path still ahead, Summary::path_bound_time_s; and the task-bound
# reference's, a lower bound for any strategy, Summary::task_bound_time_s); exits 1
# if any avoid run came below d_cr. Columns: overshoot past the path's end, deviation off the
# working segment, peak joint acceleration (rad/s^2) and the command's peak
# acceleration as a share of the robot's bound, maxima per campaign.
# Results: build/results/campaigns/<cell>-<repulsion>-<rate>-<seed>[-people-<PEOPLE>]/campaign.json,
# and per run campaign_runs.json (replay a run with the printed command).
#   bash boards/sim/campaigns.sh                      # about 40 min here
#   CELLS=config3 REPULSIONS="all_pairs closest_pair" bash boards/sim/campaigns.sh   # about 8 min
#   SEEDS_25=2 SEEDS_1K=1 bash boards/sim/campaigns.sh   # docs/scenarios.md's table, about 15 min
#   PEOPLE=1-3 SEEDS_25=1 bash boards/sim/campaigns.sh   # several people: 1000 runs per rate
set -euo pipefail
cd "$(dirname "$0")/../.."
# boards/sim/run.sh installs, builds and runs sidestep-sim with the arguments.
sim=${SIDESTEP_SIM:-build/host-release/boards/sim/sidestep-sim}
people=${PEOPLE:-1}
out=${CAMPAIGNS_OUT:-build/results/campaigns}
mkdir -p "${out}"

run_set() {  # cell repulsion rate seeds runs
  local cell=$1 repulsion=$2 rate=$3 seeds=$4 runs=$5
  for seed in $(seq 1 "${seeds}"); do
    local dir="${out}/${cell}-${repulsion}-${rate}-${seed}"
    [[ "${people}" == 1 ]] || dir="${dir}-people-${people}"
    local args=(--scenario "${cell}" --rate "${rate}" --runs "${runs}" --seed "${seed}" --repulsion "${repulsion}"
      --people "${people}" --out "${dir}" --quiet)
    if [[ -n "${SIDESTEP_SIM:-}" ]]; then "${sim}" "${args[@]}" >/dev/null; else bash boards/sim/run.sh "${args[@]}" >/dev/null; fi
    echo "${dir}/campaign.json"
  done
}

files=()
while read -r f; do files+=("$f"); done < <(for c in ${CELLS:-config1-y config1-z config1-xy config2 config3}; do
  for r in ${REPULSIONS:-all_pairs}; do
    run_set "$c" "$r" 25 "${SEEDS_25:-10}" "${RUNS_25:-1000}"; run_set "$c" "$r" 1000 "${SEEDS_1K:-4}" "${RUNS_1K:-250}"
  done
done)
python3 - "${sim}" "${files[@]}" <<'PY'
import json, sys
sim, files = sys.argv[1], sys.argv[2:]
total = {}
print(f"{'cell':12} {'repulsion':10} {'rate':>5} {'seed':>4} {'runs':>5} {'people':>6} {'redrawn':>7} | {'strategy':8} {'below d_cr':>10} {'cycles':>7} {'approach':>8} {'contacts':>8} {'worst margin':>12} {'completion':>10} {'p50 / p90 (s)':>15} | {'overshoot':>9} {'working':>7} {'accel':>6} {'cmd/bound':>9} | supervisor: runs with a stop verdict, runs it acted (first)")
bad = 0
for f in files:
    j = json.load(open(f))
    cell = j.get("base_scenario", "?")
    for k in ("avoid", "stop"):
        a = j[k]
        rep = j.get("repulsion", "?")
        t = total.setdefault((cell, rep, j["rate_hz"], k), {"runs": 0, "below": 0, "approach": 0, "contacts": 0, "worst": 1e9, "verdict": 0, "acted": 0,
                                                            "overshoot": 0, "working": 0, "accel": 0, "ratio": 0, "p50": [], "p90": [], "redrawn": 0})
        t["overshoot"] = max(t["overshoot"], a["max_overshoot_m"]); t["working"] = max(t["working"], a["max_working_deviation_m"])
        t["accel"] = max(t["accel"], a["max_joint_accel_rad_s2"]); t["ratio"] = max(t["ratio"], a.get("max_command_accel_ratio", 0))
        t["runs"] += j["runs"]; t["below"] += a["runs_below_critical"]; t["contacts"] += a["contacts"]
        t["approach"] += a.get("runs_below_critical_robot_approaching", 0)
        t["verdict"] += a["runs_supervisor_stop"]; t["acted"] += a["runs_supervisor_acted"]
        t["worst"] = min(t["worst"], a["min_margin_over_critical_m"])
        t["redrawn"] += j.get("people_redrawn", 0)
        t["final"] = max(t.get("final", 0), a.get("max_final_error_m", 0))
        t["inside"] = t.get("inside", 0) + a.get("runs_inside_fixture", 0)
        t["fixture"] = min(t.get("fixture", 1e9), a.get("min_fixture_margin_m", 1e9))
        pb = j.get("path_bound_penalty_s")
        if pb and pb.get("p50") is not None and pb["p50"] >= 0:
            t.setdefault("pb50", []).append(pb["p50"]); t.setdefault("pb90", []).append(pb["p90"])
        tb = j.get("task_bound_penalty_s")
        if tb and tb.get("p50") is not None and tb["p50"] >= 0:
            t.setdefault("tb50", []).append(tb["p50"]); t.setdefault("tb90", []).append(tb["p90"])
        p = a["time_penalty_s"]
        t["p50"].append(p["p50"]); t["p90"].append(p["p90"])
        ppl = "-".join(str(p) for p in j.get("people", [1, 1]))
        print(f"{cell:12} {rep:10} {j['rate_hz']:>5.0f} {j['seed']:>4} {j['runs']:>5} {ppl:>6} {j.get('people_redrawn', 0):>7} | {k:8} {a['runs_below_critical']:>10} {a['steps_below_critical']:>7} "
              f"{a.get('runs_below_critical_robot_approaching', 0):>8} {a['contacts']:>8} {a['min_margin_over_critical_m']:>+12.4f} {a['completion_rate']:>10.3f} {p['p50']:>7.2f} / {p['p90']:.2f} | "
              f"{a['max_overshoot_m'] * 1e3:>6.1f} mm {a['max_working_deviation_m'] * 1e3:>4.1f} mm {a['max_joint_accel_rad_s2']:>6.1f} {a.get('max_command_accel_ratio', 0):>9.3f} | "
              f"{a['runs_supervisor_stop']} / {a['runs_supervisor_acted']} ({a['first_supervisor_acted_run']})")
        if k == "avoid" and a["runs_below_critical"] > 0:
            bad += 1
            print(f"      replay: {sim} --scenario {cell} --rate {j['rate_hz']:.0f} --runs {j['runs']} --seed {j['seed']} --repulsion {rep} --people {ppl} "
                  f"--replay {a['worst_run']} --out build/results/replay")
print("totals:")
for (cell, rep, rate, k), t in sorted(total.items()):
    print(f"  {cell:12} {rep:10} {rate:>6.0f} Hz {k:5}: {t['runs']} runs, {t['below']} below d_cr ({t['approach']} with the robot approaching), {t['contacts']} with contact, worst d_min - d_cr {t['worst']:+.4f} m, "
          f"time penalty p50 {min(t['p50']):.2f}-{max(t['p50']):.2f} s, p90 {min(t['p90']):.2f}-{max(t['p90']):.2f} s, "
          f"command acceleration up to {t['ratio']:.3f} of the bound, "
          f"max overshoot {t['overshoot'] * 1e3:.1f} mm, max working deviation {t['working'] * 1e3:.1f} mm, max joint acceleration {t['accel']:.1f} rad/s^2, "
          f"supervisor stop verdict in {t['verdict']} runs, acted in {t['acted']}")
# docs/scenarios.md's table: one row per cell, repulsion and rate.
print()
print("| cell | repulsion | rate | runs | people redrawn | below d_cr (robot approaching) | worst d_min - d_cr | max overshoot | max final error | runs inside a fixture's clearance (worst margin) | penalty p50 / p90 avoid | penalty p50 / p90 stop | path-bound p50 / p90 | task-bound p50 / p90 |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for (cell, rep, rate, k), t in sorted(total.items()):
    if k != "avoid":
        continue
    st = total.get((cell, rep, rate, "stop"))
    rng = lambda xs: f"{min(xs):.2f}" if min(xs) == max(xs) else f"{min(xs):.2f}–{max(xs):.2f}"
    stop = f"{rng(st['p50'])} / {rng(st['p90'])} s" if st else "–"
    bound = f"{rng(t['pb50'])} / {rng(t['pb90'])} s" if t.get("pb50") else "–"
    task = f"{rng(t['tb50'])} / {rng(t['tb90'])} s" if t.get("tb50") else "–"
    fixture = f"{t['inside']} ({t['fixture'] * 1e3:+.2f} mm)" if t.get("fixture", 1e9) < 1e8 else "– (none)"
    print(f"| {cell} | {rep} | {rate:.0f} Hz | {t['runs']} | {t['redrawn']} | {t['below']} ({t['approach']}) | {t['worst'] * 1e3:+.1f} mm | "
          f"{t['overshoot'] * 1e3:.1f} mm | {t['final'] * 1e3:.1f} mm | {fixture} | {rng(t['p50'])} / {rng(t['p90'])} s | {stop} | {bound} | {task} |")
sys.exit(1 if bad else 0)
PY
