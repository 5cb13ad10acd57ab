#!/usr/bin/env bash
# Runs a short replay under valgrind's memcheck and fails on any leak or memory error
# (docs/development.md, "Sanitizers, fuzzing and valgrind").
#   tools/valgrind.sh [BUILD_DIR]     (default build/, built by tools/build.sh when missing)
# The log: 5 frames at 320 x 256 rendered by `optikin synth` (natively, before valgrind), replayed
# with both methods, the images decoded ahead on two threads as in a real run. Definite and
# indirect leaks and every memcheck error count; "possibly lost" and "still reachable" blocks
# (thread pools and caches of OpenCV, Ceres and glog that live until exit) do not.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
bash "$root/tools/install-deps.sh" --valgrind
[ -x "$build/optikin" ] || bash "$root/tools/build.sh" --dir "$build"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$build/optikin" synth --preset short --duration 1.0 --fps 5 --width 320 --height 256 \
  --out "$work/log" >/dev/null 2>&1
start=$(date +%s)
if valgrind --tool=memcheck --leak-check=full --show-leak-kinds=definite,indirect \
  --errors-for-leak-kinds=definite,indirect --error-exitcode=99 --num-callers=30 \
  "$build/optikin" replay "$work/log" --out "$work/out" --no-plots >"$work/replay.txt" \
  2>"$work/valgrind.txt"; then
  rc=0
else
  rc=$?
fi
summary=$(grep -E "definitely lost|indirectly lost|possibly lost|ERROR SUMMARY" "$work/valgrind.txt" | sed 's/^==[0-9]*== *//')
echo "valgrind: optikin replay of 5 frames (320x256, joint + sequential) in $(($(date +%s) - start)) s"
echo "$summary"
if [ $rc -ne 0 ]; then
  echo "valgrind: FAILED (exit $rc); the report:" >&2
  tail -n 80 "$work/valgrind.txt" >&2
  exit 1
fi
echo "valgrind: no leaks, no memory errors"
