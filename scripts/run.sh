#!/usr/bin/env bash
# The README's main job: setup and build, then the paper's experiment on the
# embedded procedural capture with the `quick` preset (`trajaug reproduce`):
# the Original, Manual and TrajAug datasets, DeepPhase phases, MANN and the LMM
# networks trained on each, every controller steered with the test sets, and
# Table 1 with the coverage and the figures, and report.html (the table, the
# figures and a three.js player of every controller's motion). About 11 minutes
# on 2 cores of a Zen 5 host, 19-25 on slower ones (docs/RESULTS.md; the stages
# run two at a time, `reproduce --jobs`).
#
# Output goes to ${TRAJAUG_OUT:-out/quick}; TRAJAUG_CONFIG picks another preset
# (configs/tiny.yaml runs the chain in a couple of minutes). A rerun redoes only
# the stages whose inputs or config changed.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
CFG="${TRAJAUG_CONFIG:-configs/quick.yaml}"
OUT="${TRAJAUG_OUT:-out/$(basename "$CFG" .yaml)}"
mkdir -p "$OUT"
build/bin/trajaug --config "$CFG" reproduce --out "$OUT"
for f in "$OUT/table1.md" "$OUT/figures/coverage.png" "$OUT/figures/test_sets.png" "$OUT/report.html" \
         "$OUT/player/three.js"; do
  [ -s "$f" ] || { echo "run: $f is missing" >&2; exit 1; }
done
echo "run: Table 1 in $OUT/table1.md (also .csv, .json); figures in $OUT/figures/; open $OUT/report.html"
