#!/usr/bin/env bash
# ctest `report_browser`: the report's player in a real browser (headless
# Chromium driven by puppeteer-core; tests/report/browser_test.mjs). Its input
# is made here with the built binary: a one-minute procedural capture, imported, and
# `trajaug view` of its walking BVH take beside 10 s of its running range in the .tadb.
# Exits 77 (ctest: skipped) when chromium, node or third_party/node is missing.
# Usage: browser_test.sh TRAJAUG_BINARY WORK_DIR   (screenshots: WORK_DIR/*.png)
set -euo pipefail
bin=$1
work=$2
src="$(cd "$(dirname "$0")/../.." && pwd)"
chromium=${TRAJAUG_CHROMIUM:-/usr/bin/chromium}
modules="$src/third_party/node/node_modules"
if [ ! -x "$chromium" ]; then echo "SKIP: no chromium at $chromium (scripts/setup.sh installs Debian's chromium)"; exit 77; fi
if ! command -v node > /dev/null 2>&1; then echo "SKIP: no node on PATH (scripts/setup.sh installs nodejs)"; exit 77; fi
if [ ! -f "$modules/three/build/three.cjs" ] || [ ! -d "$modules/puppeteer-core" ]; then
  echo "SKIP: $modules lacks three or puppeteer-core (scripts/setup.sh runs npm install --prefix third_party/node)"
  exit 77
fi
rm -rf "$work"
mkdir -p "$work"
export TRAJAUG_THREE_JS="$modules/three/build/three.cjs"
"$bin" --log-level warn synth-capture --out "$work/capture" --minutes 1 --seed 1
"$bin" --log-level warn import "$work/capture" --profile lafan1 --out "$work/capture.tadb"
take=$(ls "$work/capture"/walk*.bvh | head -n 1)  # the procedural takes: pushAndStumble, run, walk
"$bin" --log-level warn view "$take" "$work/capture.tadb:1:0-600" --out "$work/page"
exec node "$src/tests/report/browser_test.mjs" "$work" "$chromium" "$modules"
