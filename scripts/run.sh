#!/usr/bin/env bash
# The README's main job: setup and build, then the pipeline on the embedded
# procedural capture with the `quick` preset: synth-capture -> import (mirrored)
# -> augment (trajectory augmentation by motion matching) -> coverage, plus the
# control and coverage figures. Output goes to ${TRAJAUG_OUT:-out/quick}.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
OUT="${TRAJAUG_OUT:-out/quick}"
CFG=configs/quick.yaml
PY=/usr/bin/python3
[ -x "$PY" ] || PY=python3
mkdir -p "$OUT"
BIN=build/bin/trajaug
$BIN --config $CFG synth-capture --out "$OUT/capture"
$BIN --config $CFG import "$OUT/capture" --profile lafan1 --out "$OUT/source.tadb"
$BIN info "$OUT/source.tadb"
$BIN --config $CFG controls --out "$OUT/controls.csv" --plot-data "$OUT/controls"
$BIN --config $CFG augment --source "$OUT/source.tadb" --out "$OUT/trajaug.tadb"
$BIN coverage "$OUT/source.tadb" "$OUT/trajaug.tadb" --out-dir "$OUT/coverage" | tee "$OUT/coverage.txt"
$PY scripts/plot_controls.py "$OUT/controls"
$PY scripts/plot_coverage.py \
  --dataset Original "$OUT/coverage/source.coverage_paths.csv" "$OUT/coverage/source.coverage_density.csv" \
  --dataset TrajAug "$OUT/coverage/trajaug.coverage_paths.csv" "$OUT/coverage/trajaug.coverage_density.csv" \
  --out "$OUT/figure5_coverage.png"
echo "run: databases in $OUT (source.tadb, trajaug.tadb), coverage in $OUT/coverage.txt,"
echo "     figures $OUT/controls.figure2.png, $OUT/controls.figure3.png, $OUT/figure5_coverage.png"
