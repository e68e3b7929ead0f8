#!/usr/bin/env bash
# The README's main job: setup and build, then the pipeline on the embedded
# procedural capture (for now: synth-capture -> import -> info).
# Output goes to ${TRAJAUG_OUT:-out/quick}.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
OUT="${TRAJAUG_OUT:-out/quick}"
mkdir -p "$OUT"
BIN=build/bin/trajaug
$BIN synth-capture --out "$OUT/capture" --seed 1
$BIN import "$OUT/capture" --profile lafan1 --mirror --out "$OUT/source.tadb"
$BIN info "$OUT/source.tadb"
echo "run: capture in $OUT/capture, database in $OUT/source.tadb"
