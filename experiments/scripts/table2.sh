#!/usr/bin/env bash
# Table 2 (profit by method and fleet size) and the Stage I energy comparison for one city, on
# the embedded synthetic data at the default budgets (about 10 minutes per city on one core):
#   experiments/scripts/table2.sh hangzhou|shanghai [BUILD_DIR]
# Outputs in out/table2/<city> (TSRL_TABLE2_OUT): data/, runs/low, runs/tsrl, eval/speed and
# eval/table2 (results.csv, summary.csv). Pass real data instead with TSRL_TABLE2_DATA=DIR (a
# city folder made by `tsrl preprocess` and `tsrl fetch-weather`).
set -euo pipefail
CITY_NAME=${1:?usage: table2.sh hangzhou|shanghai [BUILD_DIR]}
BUILD=${2:-build}
TSRL="$BUILD/tsrl"
OUT=${TSRL_TABLE2_OUT:-out/table2/$CITY_NAME}
CITY=${TSRL_TABLE2_DATA:-$OUT/data}

if [ -z "${TSRL_TABLE2_DATA:-}" ]; then
  "$TSRL" preprocess --synthetic --config "experiments/configs/$CITY_NAME.yaml" --out "$CITY"
  "$TSRL" fetch-weather --synthetic --out "$CITY"
fi
rm -rf "$OUT/runs"
"$TSRL" train-low --data "$CITY" --out "$OUT/runs/low"
"$TSRL" eval --data "$CITY" --baseline SFG --speed max,learned --low "$OUT/runs/low" \
  --uavs 20,25,30 --seeds 0,1,2 --out "$OUT/eval/speed"
"$TSRL" train-high --data "$CITY" --low "$OUT/runs/low" --out "$OUT/runs/tsrl"
"$TSRL" eval --data "$CITY" --model "$OUT/runs/tsrl" --baseline Random,SFG,DFG \
  --speed max,learned --low "$OUT/runs/low" --uavs 20,25,30 --seeds 0,1,2 --out "$OUT/eval/table2"
