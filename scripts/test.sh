#!/usr/bin/env bash
# The README's test command: setup (packages + build), then every test with ctest.
# Usage: scripts/test.sh [--sanitize]   (--sanitize: an ASan+UBSan build in build-asan/)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh "$@"
BUILD_DIR=build
if [ "${1:-}" = "--sanitize" ]; then
  BUILD_DIR=build-asan
  export ASAN_OPTIONS=detect_leaks=0:abort_on_error=1
  export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
fi
cd "$BUILD_DIR"
ctest --output-on-failure -j"$(nproc)"
