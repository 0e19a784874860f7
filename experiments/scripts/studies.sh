#!/usr/bin/env bash
# The paper's hyperparameter and ablation studies for one city, on the outputs of table2.sh:
#   experiments/scripts/studies.sh hangzhou|shanghai [BUILD_DIR]
# Runs the λ_shape and K sweeps and `tsrl ablate` (reusing table2.sh's TSRL model and Stage I),
# two cells at a time (TSRL_STUDIES_JOBS). Outputs: out/sweeps/{lambda_shape,k}-<city>/sweep.csv
# and out/ablate/<city>/{ablation,runtime}.csv. Extra arguments for every command (e.g. a smaller
# budget, --set high.train.total_steps=30000; then the ablation trains its own TSRL) go in
# TSRL_STUDIES_ARGS. On a Slurm cluster add
# `--emit slurm --submit` to TSRL_STUDIES_ARGS and run the same script; collect afterwards by
# rerunning it with --collect.
set -euo pipefail
CITY_NAME=${1:?usage: studies.sh hangzhou|shanghai [BUILD_DIR]}
BUILD=${2:-build}
TSRL="$BUILD/tsrl"
TABLE2=${TSRL_TABLE2_OUT:-out/table2/$CITY_NAME}
OUT=${TSRL_STUDIES_OUT:-out}
JOBS=${TSRL_STUDIES_JOBS:-2}
read -r -a EXTRA <<<"${TSRL_STUDIES_ARGS:-}"
INPUTS=(--data "$TABLE2/data" --low "$TABLE2/runs/low")

for study in lambda_shape k; do
  "$TSRL" sweep --spec "experiments/sweeps/$study.yaml" "${INPUTS[@]}" \
    --out "$OUT/sweeps/$study-$CITY_NAME" --jobs "$JOBS" "${EXTRA[@]}"
done
# The ablation reuses table2.sh's TSRL model only at the default budget: the variants must be
# trained with the same budget as the TSRL they are compared with.
REUSE=()
[ ${#EXTRA[@]} -eq 0 ] && REUSE=(--model "$TABLE2/runs/tsrl")
"$TSRL" ablate "${INPUTS[@]}" "${REUSE[@]}" --out "$OUT/ablate/$CITY_NAME" --jobs "$JOBS" \
  "${EXTRA[@]}"
