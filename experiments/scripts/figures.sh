#!/usr/bin/env bash
# Every figure that can be drawn from the experiment outputs under each ROOT (default out/):
#   experiments/scripts/figures.sh [ROOT...]
# It reads, where they exist:
#   ROOT/table2/<city>/ (table2.sh; or ROOT/<city>/ when ROOT is such a table2 folder itself):
#     eval/table2/{summary,results}.csv, eval/speed/{summary,results}.csv,
#     eval/full/{summary,results}.csv, runs/low/curve.csv, runs/tsrl/curve.csv,
#     runs/<method>/seed-<s>/curve.csv and runs/scratch/<method>[/seed-<s>]/curve.csv
#     (TSRL_TRAIN_SEEDS, TSRL_TRAIN_SCRATCH)
#   ROOT/ablate/<city>/ablation.csv and runtime.csv, ROOT/sweeps/<name>/sweep.csv
#   any trace folder under ROOT (one written by `tsrl eval --trace DIR`)
# and writes every figure as PDF + PNG into ROOT/figures. A missing input is skipped with a
# one-line note; the exit code is 1 only when a plot script fails on an input that exists.
set -uo pipefail
PLOTS="$(cd "$(dirname "$0")/../plots" && pwd)"
PYTHON=/usr/bin/python3  # Debian's, which has matplotlib (a pyenv python3 may not)
export PYTHONDONTWRITEBYTECODE=1  # keep the source tree free of __pycache__
WRITTEN=()
FAILED=0

note() { echo "figures.sh: skipped $*"; }

# draw SCRIPT ARGS...: runs one plot script and remembers the PDFs it wrote.
draw() {
  local output status
  output=$("$PYTHON" "$PLOTS/$1" "${@:2}")
  status=$?
  [ -n "$output" ] && echo "$output"
  if [ $status -ne 0 ]; then
    echo "figures.sh: $1 failed (exit $status)" >&2
    FAILED=1
  fi
  while read -r line; do
    WRITTEN+=("${line#wrote }")
  done < <(grep '^wrote .*\.pdf$' <<<"$output")
}

# existing FILE...: prints the arguments that are files.
existing() {
  local file
  for file in "$@"; do [ -f "$file" ] && echo "$file"; done
}

# city_folders ROOT: the table2.sh output folders, one per city.
city_folders() {
  local parent="$1/table2" folder
  [ -d "$parent" ] || parent=$1
  for folder in "$parent"/*/; do
    if [ -d "$folder/eval" ] || [ -d "$folder/runs" ]; then
      echo "${folder%/}"
    fi
  done
}

# grid_keys SWEEP_CSV: the header's columns between `cell` and `city`, one per line.
grid_keys() {
  head -n 1 "$1" | tr -d '\r' | tr ',' '\n' | sed -n '/^cell$/,/^city$/p' | sed '1d;$d'
}

table2_figures() {
  local root=$1 figures=$2 cities=() city summaries results
  mapfile -t cities < <(city_folders "$root")
  mapfile -t summaries < <(existing "${cities[@]/%//eval/table2/summary.csv}")
  if [ ${#summaries[@]} -gt 0 ]; then
    draw plot_table2.py "${summaries[@]}" --out "$figures" --name table2_profit
    draw plot_latency.py "${summaries[@]}" --out "$figures" --name table2_latency
  else
    note "Table 2 bars and latency: no <city>/eval/table2/summary.csv under $root"
  fi
  mapfile -t summaries < <(existing "${cities[@]/%//eval/speed/summary.csv}")
  if [ ${#summaries[@]} -gt 0 ]; then
    draw plot_table2.py "${summaries[@]}" --out "$figures" --name speed_profit
  else
    note "speed-controller bars: no <city>/eval/speed/summary.csv under $root"
  fi
  mapfile -t summaries < <(existing "${cities[@]/%//eval/full/summary.csv}")
  if [ ${#summaries[@]} -gt 0 ]; then
    draw plot_table2.py "${summaries[@]}" --out "$figures" --name full_profit
  else
    note "full Table 2 bars: no <city>/eval/full/summary.csv under $root"
  fi
  for results in table2 full; do
    mapfile -t summaries < <(existing "${cities[@]/%//eval/$results/results.csv}")
    if [ ${#summaries[@]} -gt 0 ]; then
      draw plot_profiles.py "${summaries[@]}" --out "$figures" --name "${results}_profiles"
    else
      note "performance profiles: no <city>/eval/$results/results.csv under $root"
    fi
  done
  for city in "${cities[@]}"; do
    for results in table2 speed; do
      if [ -f "$city/eval/$results/results.csv" ]; then
        draw plot_breakdown.py "$city/eval/$results/results.csv" --out "$figures" \
          --name "$(basename "$city")_${results}_breakdown"
      else
        note "breakdown: no $city/eval/$results/results.csv"
      fi
    done
  done
  curve_figures "$figures" low "${cities[@]}"
  curve_figures "$figures" tsrl "${cities[@]}"
  seed_curve_figures "$figures" "${cities[@]}"
}

# seed_curve_figures FIGURES CITY...: per city and Stage II method trained over seeds
# (runs/<method>/seed-<s>) or also from scratch (runs/scratch/<method>), its curves banded over
# the seeds, the scratch runs beside the cloned ones. A single cloned run is curve_figures' job.
seed_curve_figures() {
  local figures=$1 city folder method scratch drawn=0
  for city in "${@:2}"; do
    for folder in "$city"/runs/*/; do
      folder=${folder%/}
      method=$(basename "$folder")
      case $method in low | tuned | scratch) continue ;; esac
      scratch=()
      [ -d "$city/runs/scratch/$method" ] && scratch=(--scratch "$city/runs/scratch/$method")
      if [ ${#scratch[@]} -gt 0 ] || compgen -G "$folder/seed-*/curve.csv" >/dev/null; then
        draw plot_curves.py --runs "$folder" "${scratch[@]}" --label "$(basename "$city")" \
          --out "$figures" --name "${method}_seeds_curve"
        drawn=1
      fi
    done
  done
  [ $drawn -eq 1 ] ||
    note "training curves over seeds: no <city>/runs/<method>/seed-<s>/ or runs/scratch/<method>/"
}

# curve_figures FIGURES RUN CITY...: the training curves of runs/RUN, one per city + overlay.
curve_figures() {
  local figures=$1 run=$2 city curves=() labels=()
  for city in "${@:3}"; do
    if [ -f "$city/runs/$run/curve.csv" ]; then
      curves+=("$city/runs/$run/curve.csv")
      labels+=(--label "$(basename "$city")")
    fi
  done
  if [ ${#curves[@]} -gt 0 ]; then
    draw plot_curves.py "${curves[@]}" "${labels[@]}" --out "$figures" --name "${run}_curve" \
      --diagnostics
  else
    note "training curves: no <city>/runs/$run/curve.csv"
  fi
}

ablation_figures() {
  local root=$1 figures=$2 tables
  mapfile -t tables < <(existing "$root"/ablate/*/ablation.csv)
  if [ ${#tables[@]} -gt 0 ]; then
    draw plot_ablation.py "${tables[@]}" --out "$figures" --name ablation
  else
    note "ablation bars: no $root/ablate/<city>/ablation.csv"
  fi
  mapfile -t tables < <(existing "$root"/ablate/*/runtime.csv)
  if [ ${#tables[@]} -gt 0 ]; then
    draw plot_latency.py "${tables[@]}" --out "$figures" --name table3_runtime \
      --title "Table 3: decision time of TSRL and w/o SD (median, one thread)"
  else
    note "Table 3 runtime: no $root/ablate/<city>/runtime.csv"
  fi
}

sweep_figures() {
  local root=$1 figures=$2 sweeps sweep key y
  mapfile -t sweeps < <(existing "$root"/sweeps/*/sweep.csv)
  [ ${#sweeps[@]} -gt 0 ] || note "sweep curves: no $root/sweeps/<name>/sweep.csv"
  for sweep in "${sweeps[@]}"; do
    # The headroom map is a table (paper.md): its 24 worlds over three keys make no curve.
    case $(basename "$(dirname "$sweep")") in headroom-*) continue ;; esac
    # one figure per grid key, so a sweep over two keys shows both
    while read -r key; do
      for y in profit delta; do
        draw plot_sweep.py "$sweep" --x "$key" --y "$y" --out "$figures" \
          --name "sweep_$(basename "$(dirname "$sweep")")_${key//./-}"
      done
    done < <(grid_keys "$sweep")
  done
}

trace_figures() {
  local root=$1 figures=$2 traces trace name
  mapfile -t traces < <(find "$root" -path "$figures" -prune -o -name events.csv -print \
    | sed -n 's#/[^/]*_u[0-9]*/events.csv$##p' | sort -u)
  [ ${#traces[@]} -gt 0 ] || note "case study: no trace folder (tsrl eval --trace) under $root"
  for trace in "${traces[@]}"; do
    name=${trace#"$root"}
    name=${name#/}
    name=${name:-$(basename "$trace")}  # ROOT itself is the trace folder
    draw plot_case_study.py "$trace" --out "$figures" --name "case_study_${name//\//_}"
  done
}

[ $# -gt 0 ] || set -- out
for root in "$@"; do
  root=${root%/}
  if [ ! -d "$root" ]; then
    note "$root: no such folder"
    continue
  fi
  figures="$root/figures"
  table2_figures "$root" "$figures"
  ablation_figures "$root" "$figures"
  sweep_figures "$root" "$figures"
  trace_figures "$root" "$figures"
done

echo
echo "figures written (each as .pdf and .png):"
if [ ${#WRITTEN[@]} -eq 0 ]; then
  echo "  none"
fi
for pdf in "${WRITTEN[@]}"; do
  echo "  ${pdf%.pdf}"
done
exit $FAILED
