#!/usr/bin/env bash
# The main job on the embedded synthetic data, with small budgets: synthetic Hangzhou (orders +
# wind), the heuristic baselines, a short Stage I (velocity controller), and the paper-style
# tables. Outputs go to out/demo (override with TSRL_DEMO_OUT); budgets with TSRL_DEMO_LOW_STEPS.
set -euo pipefail
BUILD=${1:-build}
TSRL="$BUILD/tsrl"
OUT=${TSRL_DEMO_OUT:-out/demo}
CITY="$OUT/data/hangzhou"
LOW_STEPS=${TSRL_DEMO_LOW_STEPS:-300000}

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
echo "== 4. Stage I: the velocity controller ($LOW_STEPS UAV transitions)"
rm -rf "$OUT/runs/low"
"$TSRL" train-low --data "$CITY" --steps "$LOW_STEPS" --out "$OUT/runs/low"
echo
echo "== 5. max vs learned speed under SFG, test days, 20 UAVs"
"$TSRL" eval --data "$CITY" --baseline SFG --speed max,learned --low "$OUT/runs/low" --uavs 20 \
  --seeds 0,1,2 --threads 2 --out "$OUT/eval/speed"
echo
echo "demo outputs: $OUT"
