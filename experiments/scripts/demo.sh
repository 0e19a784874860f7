#!/usr/bin/env bash
# The whole pipeline on the embedded synthetic data, with small budgets (a few minutes on two
# cores): synthetic Hangzhou (orders + wind) -> Stage I (velocity controller) -> Stage II
# (TSRL dispatcher) -> TSRL against Random, SFG and DFG in the paper's Table 2 layout -> a trace
# of two test days and its replay page (docs/replay.md). Outputs go to out/demo (TSRL_DEMO_OUT);
# budgets: TSRL_DEMO_LOW_STEPS, TSRL_DEMO_HIGH_STEPS.
set -euo pipefail
BUILD=${1:-build}
TSRL="$BUILD/tsrl"
OUT=${TSRL_DEMO_OUT:-out/demo}
CITY="$OUT/data/hangzhou"
LOW_STEPS=${TSRL_DEMO_LOW_STEPS:-300000}
HIGH_STEPS=${TSRL_DEMO_HIGH_STEPS:-15000}

echo "== 1. synthetic Hangzhou: orders (LaDe-D format, through the real parser)"
"$TSRL" preprocess --synthetic --config experiments/configs/hangzhou.yaml --out "$CITY"
echo
echo "== 2. synthetic 100 m wind"
"$TSRL" fetch-weather --synthetic --out "$CITY"
echo
echo "== 3. Stage I: the velocity controller ($LOW_STEPS UAV transitions)"
rm -rf "$OUT/runs/low" "$OUT/runs/tsrl"
"$TSRL" train-low --data "$CITY" --steps "$LOW_STEPS" --out "$OUT/runs/low"
echo
echo "== 4. max vs learned speed under SFG (test days, 20 UAVs)"
"$TSRL" eval --data "$CITY" --baseline SFG --speed max,learned --low "$OUT/runs/low" --uavs 20 \
  --seeds 0,1,2 --threads 2 --out "$OUT/eval/speed"
echo
echo "== 5. Stage II: the TSRL dispatcher ($HIGH_STEPS decisions, over the frozen Stage I)"
"$TSRL" train-high --data "$CITY" --low "$OUT/runs/low" --steps "$HIGH_STEPS" --out "$OUT/runs/tsrl"
echo
echo "== 6. TSRL against the heuristics (test days, Table 2 layout)"
"$TSRL" eval --data "$CITY" --model "$OUT/runs/tsrl" --baseline Random,SFG,DFG --uavs 20,25,30 \
  --seeds 0,1,2 --threads 2 --out "$OUT/eval/table2"
echo
echo "== 7. a trace of TSRL, SFG and DFG on two test days (20 UAVs) and its replay page"
rm -rf "$OUT/trace"
"$TSRL" eval --data "$CITY" --model "$OUT/runs/tsrl" --baseline SFG,DFG --uavs 20 --days 2 \
  --seeds 0 --threads 2 --trace "$OUT/trace" --out "$OUT/eval/trace"
"$TSRL" replay --trace "$OUT/trace" --data "$CITY" --out "$OUT/replay"
echo
echo "demo outputs: $OUT (tables: $OUT/eval/*/summary.csv; replay: open $OUT/replay/index.html" \
  "in a browser)"
