#!/usr/bin/env bash
# make bench: runs every benchmark and leaves build/bench/results.csv (name,value,unit).
set -euo pipefail
BUILD=${1:-build}
export TSRL_BENCH_RESULTS="$BUILD/bench/results.csv"
mkdir -p "$BUILD/bench"
rm -f "$TSRL_BENCH_RESULTS"
for bench in "$BUILD"/bench/tsrl_bench_*; do
  [[ -x "$bench" ]] || continue
  echo "== $(basename "$bench")"
  "$bench" "$BUILD/tsrl"
done
if [[ -d "$BUILD/python/tsrl" ]]; then
  echo "== python_env_bench"
  /usr/bin/python3 bench/python_env_bench.py "$BUILD"
fi
echo
echo "== $TSRL_BENCH_RESULTS"
column -s, -t < "$TSRL_BENCH_RESULTS" 2>/dev/null || cat "$TSRL_BENCH_RESULTS"
