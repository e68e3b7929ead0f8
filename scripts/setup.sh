#!/usr/bin/env bash
# Installs every Debian package trajaug needs (idempotent), then configures and
# builds a Release tree in build/ with ccache. Usage: scripts/setup.sh [--sanitize]
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  cmake g++ make ccache pkg-config
  libtorch-dev libopenblas0-openmp libgloo-dev
  libeigen3-dev libyaml-cpp-dev libspdlog-dev libfmt-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev zlib1g-dev
  python3 python3-numpy python3-matplotlib
  slurm-wlm munge chromium
)
# Node and npm for the report's player and its browser test: Debian's, unless
# the machine already has a node with npm (another origin's nodejs would clash).
if ! command -v npm > /dev/null 2>&1; then PACKAGES+=(nodejs npm); fi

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

# three.js (the report's player) and puppeteer-core (its browser test) from
# the npm registry into third_party/node (ignored by git), pinned versions.
NODE_DIR=third_party/node
if [ ! -f "$NODE_DIR/node_modules/three/build/three.module.js" ] || \
   [ ! -d "$NODE_DIR/node_modules/puppeteer-core" ]; then
  mkdir -p "$NODE_DIR"
  echo "setup: npm install three puppeteer-core into $NODE_DIR"
  npm install --prefix "$NODE_DIR" --no-audit --no-fund --loglevel=error three@0.170.0 puppeteer-core@23.11.1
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
