#!/usr/bin/env bash
# The README's main-job command: build, make a synthetic subject from the built-in mannequin
# template (known ground truth, no outside data), run every stage on it and print the summary:
# registration residuals, fit distances and the per-level error table of the paper's Tables 1-2.
#
#   bash deploy/demo.sh [WORK_DIR]        (default: ./out/demo)
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-out/demo}
bash deploy/install-deps.sh >/dev/null
bash deploy/build.sh >/dev/null
scanrig=./build/client/scanrig

rm -rf "$work" && mkdir -p "$work"
echo "== synthetic subject (mannequin, seed 1, 250k triangles, 5 mm detail)"
"$scanrig" synth --template mannequin --seed 1 --triangles 250000 --out "$work/subject"
echo "== scanrig run"
"$scanrig" run "$work/subject/scan.drc" --landmarks "$work/subject/landmarks.json" \
  --template mannequin --out "$work/result"
echo "== artifacts in $work/result:"
ls "$work/result"
