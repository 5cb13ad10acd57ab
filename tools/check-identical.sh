#!/usr/bin/env bash
# Proves a change behaviour-preserving: runs `optikin measure` and `optikin estimate --method
# both --write-measurements` with two builds on one rendered log and compares every output byte
# for byte (the run times in truth_summary.json aside). With --render it also renders the log
# with the new build and compares every file of it, images included.
#
#   tools/check-identical.sh [--preset P] [--duration S] [--render] [--out DIR] BASE [NEW]
#
# BASE and NEW are optikin binaries or git revisions (a revision is checked out and built once,
# Release, in DIR/build-<sha>; run `git worktree prune` after removing DIR). NEW defaults to
# build/optikin (tools/build.sh). The log (default: the `dataset1` preset, 82 s, ~3.5 min to
# render) is rendered once with BASE into DIR/<preset>; DIR defaults to out/identical.
# Exits 0 when everything is identical, 1 when anything differs, 2 when a step fails.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
preset=dataset1
duration=()
render=0
out="$root/out/identical"
args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --preset) preset="$2"; shift 2 ;;
    --duration) duration=(--duration "$2"); shift 2 ;;
    --render) render=1; shift ;;
    --out) out="$2"; shift 2 ;;
    -h|--help) sed -n "2,15p" "$0"; exit 0 ;;
    -*) echo "check-identical: unknown option $1" >&2; exit 2 ;;
    *) args+=("$1"); shift ;;
  esac
done
if [ ${#args[@]} -lt 1 ] || [ ${#args[@]} -gt 2 ]; then
  echo "usage: tools/check-identical.sh [--preset P] [--duration S] [--render] [--out DIR] BASE [NEW]" >&2
  exit 2
fi
mkdir -p "$out"

# run LOGFILE COMMAND...: its output into LOGFILE, shown (and the script ended) if it fails.
run() {
  local logfile="$1"
  shift
  if ! "$@" >"$logfile" 2>&1; then
    tail -n 20 "$logfile" >&2
    echo "check-identical: failed: $*" >&2
    exit 2
  fi
}


# An optikin binary for BASE or NEW: the file itself, or the revision built in a worktree.
binary() {
  local what="$1"
  if [ -f "$what" ] && [ -x "$what" ]; then
    realpath "$what"
    return
  fi
  local sha
  sha=$(git -C "$root" rev-parse --verify --quiet "$what^{commit}") || {
    echo "check-identical: '$what' is neither an optikin binary nor a git revision" >&2
    exit 2
  }
  local dir="$out/build-${sha:0:12}"
  # The worktree stays: the binary's defaults (calib/rover.yaml) are its own tree's files.
  if [ ! -d "$dir/src" ]; then
    git -C "$root" worktree prune
    git -C "$root" worktree add --force --detach "$dir/src" "$sha" >/dev/null 2>&1
  fi
  if [ ! -x "$dir/build/optikin" ]; then
    echo "check-identical: building $what (${sha:0:12}) in $dir" >&2
    cmake -S "$dir/src" -B "$dir/build" -DCMAKE_BUILD_TYPE=Release -DOPTIKIN_BUILD_TESTS=OFF \
      -DOPTIKIN_BUILD_BENCHMARKS=OFF -DCMAKE_UNITY_BUILD=ON -DCMAKE_UNITY_BUILD_BATCH_SIZE=16 \
      >/dev/null
    cmake --build "$dir/build" -j"$(nproc)" --target optikin_cli >/dev/null
  fi
  echo "$dir/build/optikin"
}

base=$(binary "${args[0]}")
new=$(binary "${args[1]:-$root/build/optikin}")
echo "base: $base"
echo "new:  $new"

log="$out/$preset"
if [ ! -f "$log/cam0/data.csv" ]; then
  rm -rf "$log"
  echo "rendering $preset with the base build into $log"
  run "$out/synth-base.log" "$base" synth --preset "$preset" "${duration[@]}" --out "$log"
fi

status=0
same() {  # same A B LABEL
  if cmp -s "$1" "$2"; then
    echo "identical  $3"
  else
    echo "DIFFERENT  $3"
    status=1
  fi
}
# truth_summary.json without its run times.
untimed() {
  python3 -c 'import json, sys
def strip(x):
    if isinstance(x, dict):
        return {k: strip(v) for k, v in x.items() if not k.endswith("_ms_per_frame") and k != "seconds"}
    if isinstance(x, list):
        return [strip(v) for v in x]
    return x
print(json.dumps(strip(json.load(open(sys.argv[1]))), indent=1, sort_keys=True))' "$1"
}

for side in base new; do
  bin=$base
  [ "$side" = new ] && bin=$new
  rm -rf "$out/$side-measure" "$out/$side-estimate"
  run "$out/$side-measure.log" "$bin" measure "$log" --out "$out/$side-measure"
  run "$out/$side-estimate.log" "$bin" estimate "$log" --out "$out/$side-estimate" --method both \
    --write-measurements
done
same "$out/base-measure/measurements.jsonl" "$out/new-measure/measurements.jsonl" \
  "optikin measure: measurements.jsonl"
for f in states.csv states_sequential.csv covariance.jsonl covariance_sequential.jsonl \
  measurements.jsonl; do
  same "$out/base-estimate/$f" "$out/new-estimate/$f" "optikin estimate: $f"
done
if [ -f "$out/base-estimate/truth_summary.json" ]; then
  untimed "$out/base-estimate/truth_summary.json" >"$out/base-summary.json"
  untimed "$out/new-estimate/truth_summary.json" >"$out/new-summary.json"
  same "$out/base-summary.json" "$out/new-summary.json" \
    "optikin estimate: truth_summary.json (run times aside)"
fi

if [ "$render" = 1 ]; then
  rm -rf "$out/$preset-new"
  run "$out/synth-new.log" "$new" synth --preset "$preset" "${duration[@]}" --out "$out/$preset-new"
  if diff -rq "$log" "$out/$preset-new" >/dev/null; then
    echo "identical  optikin synth: every file of the log ($(find "$log" -type f | wc -l) files)"
  else
    echo "DIFFERENT  optikin synth: $(diff -rq "$log" "$out/$preset-new" | wc -l) files differ"
    status=1
  fi
fi
[ "$status" = 0 ] && echo "all identical" || echo "differences found"
exit "$status"
