#!/usr/bin/env bash
# The five shipped scenarios behind each robot link: direct (in process),
# kst (the DirectServo session over TCP to the KST server emulator) at
# 25 Hz, fri (the FRI client over UDP to the controller emulator) at 1 kHz
# (1 ms send period) and 200 Hz (5 ms). Prints one markdown table row per
# run (the table of docs/scenarios.md) and exits non-zero if any run fails
# its criteria. About 5 minutes on a 2-core VM.
# Usage: bash boards/sim/links.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-build/links}
source tests/deps.sh
sidestep_install_deps
cmake --preset host-release >/dev/null
cmake --build --preset host-release -j "$(nproc)" --target sidestep-sim >/dev/null
sim=build/host-release/boards/sim/sidestep-sim
failed=0
echo "| scenario | link | rate | passed | closest (m) | cycles < d_cr | goal at (s) | final error (mm) | max qd/limit | max accel (rad/s²) | link commands | late or missed | stop |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
for sc in config1-xy config1-y config1-z config2 config3; do
  for spec in direct:25 kst:25 direct:1000 fri:1000 direct:200 fri:200; do
    link=${spec%%:*}
    rate=${spec##*:}
    d=${out}/${sc}-${link}-${rate}
    "${sim}" --scenario "${sc}" --out "${d}" --robot-link "${link}" --rate "${rate}" --no-plots --quiet >/dev/null 2>&1 || true
    python3 - "${d}/summary.json" "${sc}" "${link}" "${rate}" <<'PY' || failed=1
import json, sys
path, sc, link, rate = sys.argv[1:]
try:
    j = json.load(open(path))
except Exception as e:
    print("| %s | %s | %s | no summary: %s |" % (sc, link, rate, e))
    sys.exit(1)
l = j.get("link", {})
t = j["completion_time_s"]
print("| %s | %s | %s Hz | %s | %.4f | %d | %s | %.2f | %.3f | %.1f | %s | %s | %s |" % (
    sc, link, rate, "yes" if j["passed"] else "NO: " + "; ".join(j["failed"]), j["min_distance_m"],
    j["steps_below_critical"], "%.2f" % t if t is not None else "-", 1e3 * j["final_error_m"],
    j["max_joint_speed_ratio"], j["max_joint_accel_rad_s2"], l.get("commands_sent", "-"),
    l.get("late_or_missed", "-"), l.get("stop_reason", "-")))
sys.exit(0 if j["passed"] else 1)
PY
  done
done
exit ${failed}
