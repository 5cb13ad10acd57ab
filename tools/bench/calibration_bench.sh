#!/usr/bin/env bash
# The calibration benchmark (docs/calibration.md, "Measured"): renders the `calibration` preset
# with its perturbed truth, calibrates it (timed), renders `dataset1` with the same true rover,
# and replays it with the nominal, the calibrated and the true rover file. Prints the errors of
# the calibrated parameters and the steering/roll biases of the three replays. Figures, not
# pass/fail. Renders are kept in DIR and reused.
#   tools/bench/calibration_bench.sh [--dir DIR] [--optikin BINARY]
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
dir=out/calibration_bench
optikin="$root/build/optikin"
while [ $# -gt 0 ]; do
  case "$1" in
    --dir) dir="$2"; shift 2 ;;
    --optikin) optikin="$2"; shift 2 ;;
    *) echo "calibration_bench.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
[ -x "$optikin" ] || { echo "no $optikin: build first (bash tools/build.sh)" >&2; exit 2; }
py=/usr/bin/python3
mkdir -p "$dir"
if [ ! -f "$dir/calibration/cam0/data.csv" ]; then
  rm -rf "$dir/calibration"
  "$optikin" synth --preset calibration --out "$dir/calibration"
fi
start=$(date +%s.%N)
"$optikin" calibrate "$dir/calibration" --out "$dir/calibrated/rover.yaml"
end=$(date +%s.%N)
if [ ! -f "$dir/dataset1/cam0/data.csv" ]; then
  rm -rf "$dir/dataset1"
  "$optikin" synth --preset dataset1 --true-rover "$dir/calibration/truth/rover.yaml" \
    --out "$dir/dataset1"
fi
for which in nominal calibrated true; do
  case $which in
    nominal) rover=() ;;
    calibrated) rover=(--rover "$dir/calibrated/rover.yaml") ;;
    true) rover=(--rover "$dir/calibration/truth/rover.yaml") ;;
  esac
  "$optikin" replay "$dir/dataset1" "${rover[@]}" --methods joint --no-plots \
    --out "$dir/replay_$which" > "$dir/replay_$which.log"
done
"$py" - "$dir" "$start" "$end" <<'PY'
import json, math, sys
d, start, end = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
rep = json.load(open(d + "/calibrated/rover.yaml.report.json"))
print("\ncalibrate: %.1f s for %d of %d frames (solve %.2f s)" %
      (end - start, rep["frames_used"], rep["frames_in_log"], rep["solve_seconds"]))
print("%-26s %12s %10s %8s" % ("parameter", "error", "sigma", "err/sig"))
for p in rep["parameters"]:
    k = 180 / math.pi if p["unit"] == "rad" else 1e3
    u = "deg" if p["unit"] == "rad" else "mm"
    if not p["estimated"]:
        print("%-26s %12s  held: %s" % (p["name"] + " [" + u + "]", "-", p["held_because"]))
        continue
    e = p["after"] - p["truth"]
    print("%-26s %12.4f %10.4f %8.2f" % (p["name"] + " [" + u + "]", e * k, p["sigma"] * k,
                                         e / p["sigma"]))
t = rep.get("truth", {})
print("camera rotation error %.4f deg, translation error %.3f mm" %
      (math.degrees(t["camera_rotation_error_rad"]), t["camera_translation_error_m"] * 1e3))
print("\ndataset1 with the same true rover, joint method, bias (mean error) against the truth:")
print("%-20s %12s %12s %12s" % ("joint", "nominal", "calibrated", "true rover"))
runs = {w: json.load(open("%s/replay_%s/metrics.json" % (d, w)))["truth"]["methods"]["joint"]
        ["joints"] for w in ("nominal", "calibrated", "true")}
for j in ("front_axle_roll", "rear_axle_roll", "front_steer", "rear_steer"):
    print("%-20s %11.4f° %11.4f° %11.4f°" % (j, *(math.degrees(runs[w][j]["bias"])
                                                 for w in ("nominal", "calibrated", "true"))))
PY
