#!/usr/bin/env bash
# Fuzzes optikin's parsers with libFuzzer (docs/development.md, "Fuzzing").
#   tools/fuzz.sh [--time SECONDS] [--jobs N] [TARGET ...]
# Builds the fuzz targets with clang, AddressSanitizer and UndefinedBehaviorSanitizer in
# build-fuzz/, then runs each TARGET (default: all of camera rover urdf log_tables results png
# mcap ros1 rosbag2) for SECONDS (default 600), N at a time (default: the number of cores). Each
# starts from its seed corpus (tests/fuzz/corpus/TARGET) and the inputs that once crashed it
# (tests/fuzz/regressions/TARGET), and keeps what it learns in build-fuzz/corpus/TARGET for the
# next run. A crash, a hang (> 10 s on one input), a leak or a sanitizer report is written to
# build-fuzz/artifacts/TARGET/ and makes the script fail: add it to the regressions folder once
# fixed. Logs: build-fuzz/logs/TARGET.log.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=600
jobs=$(nproc)
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --time) seconds="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
    -*) echo "fuzz.sh: unknown option $1" >&2; exit 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
[ ${#targets[@]} -gt 0 ] || targets=(camera rover urdf log_tables results png mcap ros1 rosbag2)
for t in "${targets[@]}"; do
  [ -d "$root/tests/fuzz/corpus/$t" ] || { echo "fuzz.sh: no fuzz target '$t'" >&2; exit 2; }
done

bash "$root/tools/install-deps.sh" --fuzz
dir="$root/build-fuzz"
# -O1 with line tables: sanitizer reports keep file:line. Unity batches as in the other builds.
CXX=clang++ cmake -S "$root" -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" -DOPTIKIN_FUZZ=ON -DOPTIKIN_WERROR=ON \
  -DOPTIKIN_BUILD_TESTS=OFF -DOPTIKIN_BUILD_BENCHMARKS=OFF \
  -DCMAKE_UNITY_BUILD=ON -DCMAKE_UNITY_BUILD_BATCH_SIZE=16 >/dev/null
cmake --build "$dir" --target optikin_fuzzers -j"$(nproc)"

export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:symbolize=1
# Third-party leaks only, each with why (liburdfdom's on a URDF it refuses).
export LSAN_OPTIONS=suppressions="$root/tests/fuzz/lsan.supp":print_suppressions=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
mkdir -p "$dir/logs"
run() {
  local t=$1 work="$dir/corpus/$1" art="$dir/artifacts/$1/"
  mkdir -p "$work" "$art"
  local seeds=("$root/tests/fuzz/corpus/$t")
  [ -d "$root/tests/fuzz/regressions/$t" ] && seeds+=("$root/tests/fuzz/regressions/$t")
  # -rss_limit_mb: a parser that allocates without bound on a small input is a bug too.
  if "$dir/tests/fuzz/optikin_fuzz_$t" "$work" "${seeds[@]}" -max_total_time="$seconds" \
    -timeout=10 -rss_limit_mb=2048 -max_len=16384 -print_final_stats=1 \
    -artifact_prefix="$art" >"$dir/logs/$t.log" 2>&1; then
    local execs cov
    execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$dir/logs/$t.log" | grep -o '[0-9]*$' || echo "?")
    cov=$(grep -o 'cov: [0-9]*' "$dir/logs/$t.log" | tail -1 | grep -o '[0-9]*' || echo "?")
    echo "fuzz $t: ${seconds} s, $execs inputs, coverage $cov edges, $(ls "$work" | wc -l) corpus inputs: no crash"
  else
    echo "fuzz $t: FAILED: $(ls "$art" | head -3 | tr '\n' ' ') (log: $dir/logs/$t.log)"
    grep -m3 -E 'ERROR|optikin fuzz|runtime error|deadly signal|uncaught' "$dir/logs/$t.log" || true
    return 1
  fi
}
status=0
pids=()
names=()
for t in "${targets[@]}"; do
  while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do wait -n || status=1; done
  run "$t" &
done
while [ "$(jobs -rp | wc -l)" -gt 0 ]; do wait -n || status=1; done
exit $status
