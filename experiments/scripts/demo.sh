#!/usr/bin/env bash
# The main job on the embedded synthetic data: synthetic Hangzhou (orders + wind), then the
# paper-style tables. Outputs go to out/demo (override with TSRL_DEMO_OUT).
set -euo pipefail
BUILD=${1:-build}
TSRL="$BUILD/tsrl"
OUT=${TSRL_DEMO_OUT:-out/demo}
CITY="$OUT/data/hangzhou"

echo "== 1. synthetic Hangzhou: orders (LaDe-D format, through the real parser)"
"$TSRL" preprocess --synthetic --config experiments/configs/hangzhou.yaml --out "$CITY"
echo
echo "== 2. synthetic 100 m wind"
"$TSRL" fetch-weather --synthetic --out "$CITY"
echo
echo "== 3. heuristic baselines on the test days (Table 2 layout)"
"$TSRL" eval --data "$CITY" --baseline Random,SFG,DFG --uavs 20,25,30 --seeds 0,1,2 --threads 2 \
  --out "$OUT/eval/heuristics"
echo
echo "demo outputs: $OUT"
