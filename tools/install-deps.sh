#!/usr/bin/env bash
# Installs the Debian 12 packages optikin needs to build, test and benchmark.
#   tools/install-deps.sh [--fuzz] [--valgrind]
# Idempotent: packages already present are skipped by apt-get, and apt-get update
# runs only when something is actually missing.
set -euo pipefail

packages=(
  build-essential cmake pkg-config git
  libceres-dev libeigen3-dev libopencv-dev libapriltag-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libyaml-cpp-dev libcli11-dev nlohmann-json3-dev
  libdeflate-dev  # the fast PNG decoder's inflate (src/io/png.cc; already pulled in by libopencv-dev)
  liburdfdom-dev  # URDF models (src/io/urdf_import.cc, `optikin rover import`)
  # Bags (src/bag/): ROS 1 messages through Debian's sensor_msgs; chunks in zstd, lz4 or bz2;
  # rosbag2's sqlite3 storage.
  libsensor-msgs-dev libzstd-dev liblz4-dev libbz2-dev libsqlite3-dev
  clang-format
  python3-matplotlib  # the plots of `optikin replay` (tools/plot_replay.py)
)
# Asked for by the scripts that use them (tools/fuzz.sh, tools/valgrind.sh), not by a build.
for extra in "$@"; do
  case "$extra" in
    --fuzz) packages+=(clang libclang-rt-14-dev) ;;  # libFuzzer and the sanitizers' runtimes
    --valgrind) packages+=(valgrind) ;;
    *) echo "install-deps: unknown option $extra" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  echo "install-deps: missing packages (${missing[*]}); run as root or install them with apt-get" >&2
  exit 1
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}"
