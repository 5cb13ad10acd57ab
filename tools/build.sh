#!/usr/bin/env bash
# Configures and builds optikin. Used by tools/demo.sh and tools/test.sh; idempotent.
#   tools/build.sh [--dir DIR] [--sanitize] [--no-tests] [-- extra cmake args]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
dir="$root/build"
sanitize=""
tests=ON
extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --dir) dir="$2"; shift 2 ;;
    --sanitize) sanitize="address,undefined"; shift ;;
    --no-tests) tests=OFF; shift ;;
    --) shift; extra=("$@"); break ;;
    *) echo "build.sh: unknown option $1" >&2; exit 2 ;;
  esac
done

bash "$root/tools/install-deps.sh"

build_type=Release
flags=()
if [ -n "$sanitize" ]; then
  # -O1 with line tables only: sanitizer reports keep file:line, and the build takes half the
  # time of -O2 -g (4.9 against 9.8 min on 2 cores), the tests as long.
  build_type=RelWithDebInfo
  flags=("-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG")
fi
# Unity builds: each target's sources compiled 16 at a time, so Ceres, Eigen and OpenCV headers
# are parsed once per batch instead of once per file (Release from scratch: 3.1 instead of
# 4.2 min on 2 cores).
cmake -S "$root" -B "$dir" -DCMAKE_BUILD_TYPE="$build_type" -DOPTIKIN_WERROR=ON \
  -DCMAKE_UNITY_BUILD=ON -DCMAKE_UNITY_BUILD_BATCH_SIZE=16 \
  -DOPTIKIN_BUILD_TESTS="$tests" -DOPTIKIN_SANITIZE="$sanitize" "${flags[@]}" "${extra[@]}" >/dev/null
cmake --build "$dir" -j"$(nproc)"
