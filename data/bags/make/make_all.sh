#!/usr/bin/env bash
# Writes the bag fixtures of data/bags/ with writers independent of optikin's readers: the npm
# @mcap/core writer (MCAP), sql.js (rosbag2 sqlite3), Debian's rosbag (ROS 1). Run once, from a
# built tree; the outputs are committed (docs/log-format.md, "Bags"). Needs npm and
# python3-rosbag python3-sensor-msgs python3-yaml.
#   data/bags/make/make_all.sh [OPTIKIN]      (default build/optikin)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../../.." && pwd)
optikin=${1:-$root/build/optikin}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# Five frames of the default rover at 640 x 512, JPEG (the drive the fixtures hold).
"$optikin" synth --preset short --duration 0.3 --width 640 --height 512 --jpeg --out "$work/log" >/dev/null
"$optikin" camera convert "$work/log/camera.yaml" "$work/camera_info.yaml" --to ros >/dev/null
/usr/bin/python3 "$here/plan.py" "$work/log" "$work/camera_info.yaml" "$work/plan.json"
cd "$here"
npm ci --no-audit --no-fund >/dev/null
rm -rf "$here/../rover_db3" "$here/../rover_db3_zstd"
node make_mcap.mjs "$work/plan.json" "$here/.."
node make_db3.mjs "$work/plan.json" "$here/.."
/usr/bin/python3 make_ros1.py "$work/plan.json" "$here/.."
# The log the bags were made from, for the tests that compare a bag with its folder.
cp "$work/log/truth/data.csv" "$here/../rover_truth.csv"
ls -la "$here/.."
