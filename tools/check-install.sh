#!/usr/bin/env bash
# Installs optikin from build/ into a scratch prefix and builds a tiny consumer project against
# it with find_package(optikin), proving the exported CMake package works.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
prefix=$(mktemp -d)
trap 'rm -rf "$prefix"' EXIT
cmake --install "$root/build" --prefix "$prefix/usr" >/dev/null
cmake -S "$root/tests/consumer" -B "$prefix/consumer" -DCMAKE_PREFIX_PATH="$prefix/usr" >/dev/null
cmake --build "$prefix/consumer" -j"$(nproc)" >/dev/null
"$prefix/consumer/consumer" "$root/calib/fisheye_190.yaml"
