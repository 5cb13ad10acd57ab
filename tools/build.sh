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
[ -n "$sanitize" ] && build_type=RelWithDebInfo
cmake -S "$root" -B "$dir" -DCMAKE_BUILD_TYPE="$build_type" -DOPTIKIN_WERROR=ON \
  -DOPTIKIN_BUILD_TESTS="$tests" -DOPTIKIN_SANITIZE="$sanitize" "${extra[@]}" >/dev/null
cmake --build "$dir" -j"$(nproc)"
