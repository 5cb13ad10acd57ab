#!/usr/bin/env bash
# The README's main job: installs what optikin needs, builds it and runs `optikin demo`.
# Arguments are passed to `optikin demo` (e.g. --out DIR).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/tools/build.sh" --no-tests
exec "$root/build/optikin" demo --out "$root/out/demo" "$@"
