#!/usr/bin/env bash
# Table 2 (profit by method and fleet size) for one city, on the embedded synthetic data at the
# default budgets (about 15 minutes per city on one core):
#   experiments/scripts/table2.sh hangzhou|shanghai [BUILD_DIR]
# Outputs in out/table2/<city> (TSRL_TABLE2_OUT): data/, runs/tuned (the best constant speed per
# fleet size), runs/low (Stage I), runs/tsrl (Stage II), eval/speed (SFG flown by max, tuned and
# learned), eval/table2 (every heuristic and TSRL, each with every speed controller) and a
# traced eval of SFG, DFG and TSRL on two test days (eval/trace, for figures and replay), then
# the learned baselines (TSRL_TABLE2_LEARNED, default "smore d2sn deco dyps"; each trained by the
# same Stage II trainer over the same Stage I) and the full table eval/full: every method flown
# by the learned controller and at v_max (the learned ones found under runs/ by their --method
# name). Pass
# real data instead with TSRL_TABLE2_DATA=DIR (a city folder made by `tsrl preprocess` and
# `tsrl fetch-weather`). Every Δ in the tables is paired over the same days and seeds, with its
# 95 % interval in summary.csv. TSRL_TRAIN_SEEDS=0,1,2 trains every learned method once per seed
# (runs/<method>/seed-<s>) and the tables are over those runs (docs/running.md §14).
set -euo pipefail
CITY_NAME=${1:?usage: table2.sh hangzhou|shanghai [BUILD_DIR]}
BUILD=${2:-build}
TSRL="$BUILD/tsrl"
OUT=${TSRL_TABLE2_OUT:-out/table2/$CITY_NAME}
CITY=${TSRL_TABLE2_DATA:-$OUT/data}
FLEETS=20,25,30
SEEDS=0,1,2
TRAIN_SEEDS=${TSRL_TRAIN_SEEDS:-}
[[ -z $TRAIN_SEEDS || $TRAIN_SEEDS =~ ^[0-9]+(,[0-9]+)*$ ]] ||
  { echo "table2.sh: TSRL_TRAIN_SEEDS must be seeds separated by commas, not '$TRAIN_SEEDS'" >&2; exit 2; }

# train METHOD: train-high once (runs/METHOD) or once per training seed (runs/METHOD/seed-S);
# sets MODELS to the --model arguments of its runs.
train() {
  local method=$1 seed
  MODELS=()
  if [ -z "$TRAIN_SEEDS" ]; then
    "$TSRL" train-high --method "$method" --data "$CITY" --low "$OUT/runs/low" \
      --out "$OUT/runs/$method"
    MODELS=(--model "$OUT/runs/$method")
    return
  fi
  for seed in ${TRAIN_SEEDS//,/ }; do
    "$TSRL" train-high --method "$method" --data "$CITY" --low "$OUT/runs/low" --seed "$seed" \
      --out "$OUT/runs/$method/seed-$seed"
    MODELS+=(--model "$OUT/runs/$method/seed-$seed")
  done
}

if [ -z "${TSRL_TABLE2_DATA:-}" ]; then
  "$TSRL" preprocess --synthetic --config "experiments/configs/$CITY_NAME.yaml" --out "$CITY"
  "$TSRL" fetch-weather --synthetic --out "$CITY"
fi
rm -rf "$OUT/runs"
"$TSRL" tune-speed --data "$CITY" --uavs $FLEETS --out "$OUT/runs/tuned"
"$TSRL" train-low --data "$CITY" --out "$OUT/runs/low"
"$TSRL" eval --data "$CITY" --baseline SFG --speed max,tuned,learned --low "$OUT/runs/low" \
  --tuned "$OUT/runs/tuned" --uavs $FLEETS --seeds $SEEDS --out "$OUT/eval/speed"
train tsrl
TSRL_MODELS=("${MODELS[@]}")
"$TSRL" eval --data "$CITY" "${TSRL_MODELS[@]}" --baseline Random,SFG,DFG \
  --speed max,tuned,learned --low "$OUT/runs/low" --tuned "$OUT/runs/tuned" --uavs $FLEETS \
  --seeds $SEEDS --out "$OUT/eval/table2"
# A traced day for the case-study figure and the replay page (2 test days, seed 0, 20 UAVs).
"$TSRL" eval --data "$CITY" "${TSRL_MODELS[@]:0:2}" --baseline SFG,DFG --low "$OUT/runs/low" \
  --uavs 20 --days 2 --trace "$OUT/eval/trace" --out "$OUT/eval/traced"
# The learned baselines and the full Table 2.
read -r -a LEARNED <<<"${TSRL_TABLE2_LEARNED:-smore d2sn deco dyps}"
NAMES=Random,SFG,DFG
for method in "${LEARNED[@]}"; do
  train "$method"
  NAMES+=",$method"
done
"$TSRL" eval --data "$CITY" --models "$OUT/runs" --baseline "$NAMES,TSRL" --speed learned,max \
  --low "$OUT/runs/low" --uavs $FLEETS --seeds $SEEDS --out "$OUT/eval/full"
