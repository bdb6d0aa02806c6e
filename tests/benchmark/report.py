#!/usr/bin/env python3
"""Summarise Google Benchmark repetitions and callgrind counts.

Per benchmark: the median and the maximum over repetitions (ns per item,
where an item is a capsule pair, a kinematics evaluation or a control
cycle), and the ratio reference / sidestep from the same run.
"""
import json
import platform
import sys


def main(raw_path, cg_path, json_out, md_out):
    raw = json.load(open(raw_path))
    per = {}
    for b in raw["benchmarks"]:
        if b.get("run_type") != "iteration":
            continue
        name = b["run_name"]
        if "s_per_pair" in b:
            ns = b["s_per_pair"] * 1e9
        elif "items_per_second" in b:
            ns = 1e9 / b["items_per_second"]
        else:
            ns = b["real_time"]  # one cycle per iteration, already ns
        entry = per.setdefault(name, {"ns": [], "max_abs_diff_m": b.get("max_abs_diff_m")})
        entry["ns"].append(ns)
    rows = {}
    for name, e in per.items():
        xs = sorted(e["ns"])
        med = xs[len(xs) // 2] if len(xs) % 2 else 0.5 * (xs[len(xs) // 2 - 1] + xs[len(xs) // 2])
        rows[name] = {"median_ns": med, "max_ns": xs[-1], "repetitions": len(xs),
                      "max_abs_diff_m": e["max_abs_diff_m"]}

    def ratio(ref, ours):
        if ref in rows and ours in rows:
            return rows[ref]["median_ns"] / rows[ours]["median_ns"]
        return None

    ratios = {
        "pair: fcl narrowphase / sidestep": ratio("BM_Pair_fcl_narrowphase", "BM_Pair_sidestep"),
        "pair: fcl::distance / sidestep": ratio("BM_Pair_fcl_distance", "BM_Pair_sidestep"),
        "kinematics: kdl / sidestep": ratio("BM_Kinematics_kdl", "BM_Kinematics_sidestep"),
    }
    for n in (5, 50, 500, 1000):
        # The reference takes the closest pair, as the paper's law does.
        ratios[f"cycle {n}: fcl+kdl / sidestep closest_pair"] = ratio(f"BM_Cycle_fcl_kdl/{n}",
                                                                      f"BM_Cycle_sidestep/{n}/closest_pair:1")
        ratios[f"cycle {n}: sidestep all_pairs / closest_pair"] = ratio(f"BM_Cycle_sidestep/{n}/closest_pair:0",
                                                                        f"BM_Cycle_sidestep/{n}/closest_pair:1")
    for n in (1, 3, 6):
        for k, law in ((0, "all_pairs"), (1, "closest_pair")):
            # Against one person in the same obstacle set (the shipped
            # 32-capsule ObstacleSet; BM_Cycle_sidestep/5 is the same scene in
            # a 1024-capsule set).
            ratios[f"cycle {n} people / 1 person, {law}"] = ratio(f"BM_Cycle_people/people:{n}/closest_pair:{k}",
                                                                   f"BM_Cycle_people/people:1/closest_pair:{k}")
        ratios[f"cell cycle {n} people / 1 person"] = ratio(f"BM_Cell_people/people:{n}", "BM_Cell_people/people:1")
    for n in (50, 500, 1000):
        for dense in (0, 1):
            scene = "many_within_d0" if dense else "near_human"
            ratios[f"set minimum {n} ({scene}): scalar / batch"] = ratio(f"BM_MinDistance_scalar/{n}/dense:{dense}",
                                                                          f"BM_MinDistance_batch/{n}/dense:{dense}")
    ratios["all 3 x 1000 distances: scalar / batch"] = ratio("BM_AllDistances_scalar", "BM_AllDistances_batch")
    ratios["segment-box: fcl::distance / sidestep"] = ratio("BM_FixtureDistance_fcl", "BM_FixtureDistance_sidestep/point:0")
    callgrind, callgrind_distance = {}, {}
    for line in open(cg_path):
        parts = line.split()
        if len(parts) == 2:
            # distance/ROUTINE/SCENE/N lines come from distance_once.
            (callgrind_distance if parts[0].startswith("distance/") else callgrind)[parts[0]] = int(parts[1])
    ctx = raw.get("context", {})
    machine = {"host": ctx.get("host_name"), "cpus": ctx.get("num_cpus"),
               "mhz_per_cpu": ctx.get("mhz_per_cpu"), "machine": platform.machine(),
               "date": ctx.get("date"), "library_build_type": ctx.get("library_build_type")}
    result = {"machine": machine, "benchmarks": rows, "ratios": ratios,
              "callgrind_instructions_per_cycle_32_obstacles": callgrind,
              "callgrind_instructions_distance": callgrind_distance}
    json.dump(result, open(json_out, "w"), indent=2)

    lines = [f"Machine: {machine['cpus']} CPUs at {machine['mhz_per_cpu']} MHz ({machine['machine']}), {machine['date']}",
             "", "| benchmark | median ns/item | max ns/item | max abs diff (m) |", "|---|---|---|---|"]
    for name in sorted(rows, key=lambda n: (n.split("_")[1], n)):
        r = rows[name]
        diff = "" if r["max_abs_diff_m"] is None else f"{r['max_abs_diff_m']:.3g}"
        lines.append(f"| {name} | {r['median_ns']:.1f} | {r['max_ns']:.1f} | {diff} |")
    lines += ["", "| ratio (reference / sidestep, medians) | value |", "|---|---|"]
    for k, v in ratios.items():
        lines.append(f"| {k} | {'n/a' if v is None else f'{v:.2f}x'} |")
    lines += ["", "| callgrind: one cycle, 32 obstacles | instructions |", "|---|---|"]
    for k, v in callgrind.items():
        lines.append(f"| {k} | {v} |")
    lines += ["", "| callgrind: one set minimum or every distance, 3 robot capsules | instructions |", "|---|---|"]
    for k, v in callgrind_distance.items():
        lines.append(f"| {k} | {v} |")
    open(md_out, "w").write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main(*sys.argv[1:5])
