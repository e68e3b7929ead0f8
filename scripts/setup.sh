#!/usr/bin/env bash
# Installs every Debian package trajaug needs (idempotent), then configures and
# builds a Release tree in build/ with ccache. Usage: scripts/setup.sh [--sanitize]
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  cmake g++ make ccache pkg-config
  libtorch-dev libopenblas0-openmp libgloo-dev
  libeigen3-dev libyaml-cpp-dev libspdlog-dev libfmt-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-numpy python3-matplotlib
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}"
fi

BUILD_DIR=build
EXTRA=()
if [ "${1:-}" = "--sanitize" ]; then
  BUILD_DIR=build-asan
  # LibTorch itself is not built with the sanitizers: its side is left out here
  # (the Release pass tests it).
  EXTRA=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DTRAJAUG_SANITIZE=ON -DTRAJAUG_BUILD_BENCH=OFF -DTRAJAUG_WITH_TORCH=OFF)
else
  EXTRA=(-DCMAKE_BUILD_TYPE=Release)
fi
export CCACHE_DIR="${CCACHE_DIR:-$HOME/.cache/ccache}"
cmake -S . -B "$BUILD_DIR" "${EXTRA[@]}" > /dev/null
cmake --build "$BUILD_DIR" -j"$(nproc)"
echo "setup: built $BUILD_DIR/bin/trajaug"
