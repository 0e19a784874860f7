#!/usr/bin/env bash
# Every table and figure of the paper's study, both cities, from scratch, in one command:
#   experiments/scripts/paper.sh [--out DIR] [--jobs N] [--build DIR] [--cities "hangzhou shanghai"]
#                                [--studies ablate,lambda_shape,k,regime,headroom | none]
#                                [--slurm [--dry-run] [--partition P] [--time T] [--mem M]
#                                 [--sbatch-arg --name=value]...]
# For each city: the synthetic city (orders + wind), tune-speed, Stage I, TSRL and the four
# learned baselines (Stage II), Table 2 (every method with the learned controller and at v_max),
# the speed table, the ablation with Table 3, the λ_shape and K studies, the regime map, the
# headroom map (where a planner wins by dispatching: Rollout against SFG, no Stage II); then
# every figure (figures.sh) and DIR/paper.md, which gathers every table (paper_md.py).
# --studies names the studies to run after Table 2 (default: all five; `none`: Table 2 alone).
# Table 2 always runs, since every study builds on its city, its Stage I and its TSRL; a folder
# run with fewer studies can be rerun with more, and only the new ones run (then the figures and
# paper.md, since a task after one that runs again runs again too).
#
# The work is a graph of tasks (one tsrl command or a few each); DIR/tasks/<id>.sh is each
# task's script, DIR/logs/<id>.log its output, DIR/timing.tsv its seconds and DIR/sessions.tsv
# each local invocation's wall time and how it ended (a run stopped and resumed has several
# lines; paper.md adds them up). Locally the tasks run side by side (--jobs, default all cores;
# each task gets one thread), a task as soon as the ones it needs are done. With --slurm each study's tasks of one depth are one job array, submitted
# with --dependency=afterok on the arrays it needs (--dry-run writes the scripts and prints the
# sbatch commands instead). Rerunning skips every task that completed with the command it has now
# (DIR/done/<id> holds its script's checksum); training tasks continue their checkpoints.
#
# Budgets (TSRL_PAPER_BUDGET): `default` (the presets' budgets; DIR defaults to out/paper) or
# `smoke` (tiny cities and budgets, a few minutes on two cores, for checking the chain; DIR
# defaults to out/paper-smoke). A DIR holds one budget: another one is refused. A later run may
# add cities to a DIR; paper.md gathers every city run in it.
# Training runs (docs/running.md §14): TSRL_TRAIN_SEEDS=0,1,2 trains every learned dispatcher of
# Table 2, the ablation and the λ_shape and K studies once per seed (runs/<method>/seed-<s>) and
# every table is over the runs; TSRL_TRAIN_SCRATCH=1 also trains each Table 2 method from scratch
# (high.train.init=random, rows "TSRL (scratch)", ...; a later run may add it to a DIR);
# TSRL_TRAIN_TEACHER=tsrl,dyps also clones those methods from the Rollout planner with two
# DAgger rounds (rows "TSRL (rollout teacher)", ...; a later run may add methods). Unset: one
# run each, cloned from SFG.
# DIR is a new or empty folder or one paper.sh made (it holds paper.yaml); every option is checked
# before anything is written.
# Exit codes: 0 all done (or submitted), 1 a task failed (its log is named), 2 bad usage,
# 130 / 143 / 129 stopped by SIGINT / SIGTERM / SIGHUP (passed on to the running tasks).
set -euo pipefail

set -f  # no pathname expansion anywhere: every list here is split on spaces only
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
SELF="$HERE/paper.sh"

die_usage() {
  echo "paper.sh: error: $*" >&2
  exit 2
}

# EPOCHREALTIME (5.0) and wait -n -p (5.1).
if [ "${BASH_VERSINFO[0]}" -lt 5 ] || { [ "${BASH_VERSINFO[0]}" -eq 5 ] && [ "${BASH_VERSINFO[1]}" -lt 1 ]; }; then
  die_usage "needs bash 5.1 or newer (this is $BASH_VERSION)"
fi

# ---------------------------------------------------------------------------------------------
# Running one task (locally, or as a Slurm array task): its log, its time, its done mark.

# run_task OUT ID: runs OUT/tasks/ID.sh once (a task already done, or running under another
# paper.sh, is skipped), logging to OUT/logs/ID.log; the exit status is the task's.
run_task() {
  local out=$1 id=$2 start status
  # A signal to the task's process group is for its tsrl: this shell waits for it and records
  # how it ended (a trap, unlike an ignored signal, does not pass on to the commands).
  trap : INT TERM HUP
  mkdir -p "$out/logs" "$out/done" "$out/locks"
  exec {lock}>"$out/locks/$id"
  if ! flock -n "$lock"; then
    echo "paper.sh: task $id is running elsewhere (another paper.sh or Slurm job)" >&2
    return 75
  fi
  task_done "$out" "$id" && return 0
  local ran
  ran=$(script_sum "$out" "$id")
  start=$EPOCHREALTIME
  set +e
  (cd "$ROOT" && exec bash "$out/tasks/$id.sh") >"$out/logs/$id.log" 2>&1
  status=$?
  set -e
  # id, start (Unix seconds), seconds, exit status
  printf '%s\t%s\t%s\t%d\n' "$id" "$start" "$(elapsed_since "$start")" "$status" \
    >>"$out/timing.tsv"
  if [ $status -eq 0 ]; then
    echo "$ran" >"$out/done/$id.tmp"
    mv -f "$out/done/$id.tmp" "$out/done/$id"
  fi
  return $status
}

# script_sum OUT ID: the checksum of the task's script, which its done mark records.
script_sum() {
  sha256sum <"$1/tasks/$2.sh" | cut -d' ' -f1
}

# task_done OUT ID: whether the task completed with the script it has now. A task whose command
# changed (another --build, more training runs to evaluate, a report over more studies) runs
# again; an empty mark (older paper.sh, or made by hand) counts as done.
task_done() {
  [ -f "$1/done/$2" ] || return 1
  local mark
  mark=$(<"$1/done/$2")
  [ -z "$mark" ] || [ "$mark" = "$(script_sum "$1" "$2")" ]
}

# elapsed_since EPOCHREALTIME: seconds since then, one decimal.
elapsed_since() {
  local now=$EPOCHREALTIME
  local tenths=$(((${now/./} - ${1/./}) / 100000))
  echo "$((tenths / 10)).$((tenths % 10))"
}

# A sweep task's check that the spec has the cells paper.sh schedules (it lists them by number).
if [ "${1:-}" = "--expect-cells" ]; then
  [ $# -eq 3 ] || die_usage "--expect-cells takes a sweep folder and a count"
  found=$(find "$2" -mindepth 1 -maxdepth 1 -name 'cell-*' -type d -printf . | wc -c)
  [ "$found" -eq "$3" ] || die_usage "$2 has $found cells but paper.sh schedules $3:" \
    "its spec changed; update the count in experiments/scripts/paper.sh"
  exit 0
fi

# A sweep cell whose config is exactly that of Table 2's TSRL (the default λ_shape, the default
# K) would train the same model again (same config, seed, threads, Stage I): link that model as
# the cell's train-high instead, as `tsrl ablate --model` does. Compared as tsrl resolves both.
# With training seeds (TSRL_TRAIN_SEEDS) MODEL holds seed-<s> runs, each compared with the
# cell's config at that seed.
if [ "${1:-}" = "--reuse-if-same" ]; then
  [ $# -ge 7 ] || die_usage "--reuse-if-same takes CELL MODEL TSRL DATA SEEDS KEY=VALUE [--set ...]"
  cell=$2 model=$3 tsrl=$4 data=$5 seeds=$6 point=$7
  shift 7
  same=1
  for seed in ${seeds//,/ }; do
    run=$model seed_set=()
    [ "$seed" = - ] || run=$model/seed-$seed seed_set=(--set "high.train.seed=$seed")
    wanted=$("$tsrl" config --config "$data/config.yaml" "$@" --set "$point" "${seed_set[@]}")
    [ -f "$run/config.yaml" ] && [ "$wanted" = "$(grep -v '^#' "$run/config.yaml")" ] || same=0
  done
  if [ $same -eq 1 ] && [ ! -e "$cell/train-high" ]; then
    ln -s "$model" "$cell/train-high"
    echo "paper.sh: $cell ($point) is the config of $model: its train-high links to it"
  fi
  exit 0
fi

if [ "${1:-}" = "--run-task" ]; then
  [ $# -eq 3 ] || die_usage "--run-task takes OUT and a task id"
  # The task runs from the source tree: OUT as seen from here.
  out=$(cd -- "$2" 2>/dev/null && pwd) || die_usage "--run-task: '$2' is not a folder"
  [[ $3 =~ ^[a-z0-9][a-z0-9_-]*$ ]] && [ -f "$out/tasks/$3.sh" ] || die_usage "--run-task: $out has no task '$3' (no tasks/$3.sh)"
  run_task "$out" "$3"
  exit $?
fi

# ---------------------------------------------------------------------------------------------
# Options. Every one is checked before anything is written: a refused run leaves no trace.

OUT=
OUT_GIVEN=0
JOBS=$(nproc)
BUILD=build
CITIES="hangzhou shanghai"
ALL_STUDIES="ablate lambda_shape k regime headroom"
STUDIES=${ALL_STUDIES// /,}
SLURM=0
DRY_RUN=0
SBATCH_ARGS=()
# The options the job scripts and the sbatch command line set themselves (docs/running.md §13).
# sbatch takes any unique prefix of a long option (--arr for --array), so a prefix is refused too.
SBATCH_OWN="array output error chdir ntasks cpus-per-task dependency parsable wrap job-name
  kill-on-invalid-dep"
# sbatch_own NAME: the option of the job scripts' own that NAME spells or abbreviates, if any.
sbatch_own() {
  local own
  for own in $SBATCH_OWN; do
    [[ $own != "$1"* ]] || { echo "$own" && return 0; }
  done
  return 1
}
while [ $# -gt 0 ]; do
  case $1 in
    --out | --jobs | --build | --cities | --studies | --partition | --time | --mem | --sbatch-arg)
      [ $# -ge 2 ] || die_usage "$1 needs a value"
      [[ $2 != -* ]] || [ "$1" = --sbatch-arg ] || die_usage "$1 needs a value, not '$2'"
      [ -n "$2" ] || [ "$1" = --studies ] || die_usage "$1 needs a value, not ''"
      # A line break would split a list or a Slurm script's line; no option holds one.
      [[ $2 != *[[:cntrl:]]* ]] ||
        die_usage "$1 holds a control character (a line break, a tab, ...): $(printf '%q' "$2")"
      ;;&
    --out) OUT=$2; OUT_GIVEN=1; shift 2 ;;
    --jobs) JOBS=$2; shift 2 ;;
    --build) BUILD=$2; shift 2 ;;
    --cities) CITIES=$2; shift 2 ;;
    --studies) STUDIES=$2; shift 2 ;;
    --slurm) SLURM=1; shift ;;
    --dry-run) DRY_RUN=1; shift ;;
    --partition | --time | --mem) SBATCH_ARGS+=("$1=$2"); shift 2 ;;
    --sbatch-arg)
      [[ $2 =~ ^--([a-z][a-z-]*)(=.*)?$ ]] ||
        die_usage "--sbatch-arg takes one sbatch option as --name=value, not '$2'"
      if own=$(sbatch_own "${BASH_REMATCH[1]}"); then
        [ "$own" = "${BASH_REMATCH[1]}" ] ||
          die_usage "--sbatch-arg $2: sbatch may read --${BASH_REMATCH[1]} as --$own (it takes" \
            "any unique prefix of an option), which paper.sh's job scripts set themselves"
        die_usage "--sbatch-arg $2: paper.sh's job scripts set --$own themselves"
      fi
      SBATCH_ARGS+=("$2")
      shift 2
      ;;
    -h | --help) awk 'NR > 1 && !/^#/ { exit } NR > 1 { sub(/^# ?/, ""); print }' "$SELF"; exit 0 ;;
    *) die_usage "unknown argument '$1' (see --help)" ;;
  esac
done
MAX_JOBS=1024
[[ $JOBS =~ ^[1-9][0-9]{0,3}$ ]] && [ "$JOBS" -le $MAX_JOBS ] ||
  die_usage "--jobs must be an integer from 1 to $MAX_JOBS, not '$JOBS'"
[ $DRY_RUN -eq 0 ] || [ $SLURM -eq 1 ] || die_usage "--dry-run goes with --slurm"
# Cities: preset names (they become task ids, folder names and words of the job scripts).
read -r -a CITY_LIST <<<"$CITIES"
[ ${#CITY_LIST[@]} -gt 0 ] || die_usage "--cities names no city"
for city in "${CITY_LIST[@]}"; do
  [[ $city =~ ^[a-z][a-z0-9_]*$ ]] && [ -f "$ROOT/experiments/configs/$city.yaml" ] ||
    die_usage "--cities: no city preset '$city' (experiments/configs has hangzhou, shanghai)"
done
[ "$(printf '%s\n' "${CITY_LIST[@]}" | sort -u | wc -l)" -eq ${#CITY_LIST[@]} ] ||
  die_usage "--cities names a city twice: '$CITIES'"
CITIES="${CITY_LIST[*]}"
# Studies: a comma list of ALL_STUDIES, each once, or none.
[ -n "$STUDIES" ] || die_usage "--studies needs names (or none, for Table 2 alone)"
[ "$STUDIES" != none ] || STUDIES=
[[ $STUDIES =~ ^([a-z0-9_]+(,[a-z0-9_]+)*)?$ ]] ||
  die_usage "--studies takes names separated by commas (ablate,k), not '$STUDIES'"
for study in ${STUDIES//,/ }; do
  [[ " $ALL_STUDIES " == *" $study "* ]] ||
    die_usage "--studies: no study '$study' (the studies are ${ALL_STUDIES// /, }, or none)"
done
[ "$(tr ',' '\n' <<<"$STUDIES" | sort -u | wc -l)" -eq "$(tr ',' '\n' <<<"$STUDIES" | wc -l)" ] ||
  die_usage "--studies names a study twice: '$STUDIES'"
# wants STUDY: whether --studies names it.
wants() { [[ ",$STUDIES," == *",$1,"* ]]; }
BUDGET=${TSRL_PAPER_BUDGET:-default}
case $BUDGET in
  default) OUT=${OUT:-out/paper} ;;
  smoke) OUT=${OUT:-out/paper-smoke} ;;
  *) die_usage "TSRL_PAPER_BUDGET must be default or smoke, not '$BUDGET'" ;;
esac

# Training seeds and scratch runs (unset: one cloned run per method, in runs/<method>). A seed
# names a folder (seed-<s>) and is high.train.seed: written as tsrl writes it (no leading zero,
# no sign), within its range, each once.
MAX_SEED=9000000000000000  # high.train.seed's range (lib/core/config/schema_fields.h)
TRAIN_SEEDS=${TSRL_TRAIN_SEEDS:-}
SCRATCH=${TSRL_TRAIN_SCRATCH:-0}
if [ -n "$TRAIN_SEEDS" ]; then
  [[ $TRAIN_SEEDS =~ ^[0-9]+(,[0-9]+)*$ ]] ||
    die_usage "TSRL_TRAIN_SEEDS must be seeds separated by commas (0,1,2), not" \
      "$(printf '%q' "$TRAIN_SEEDS")"
  for seed in ${TRAIN_SEEDS//,/ }; do
    [[ $seed =~ ^(0|[1-9][0-9]{0,15})$ ]] && [ "$seed" -le $MAX_SEED ] ||
      die_usage "TSRL_TRAIN_SEEDS: '$seed' is not a seed as tsrl writes one (an integer from 0" \
        "to $MAX_SEED without leading zeros)"
  done
  [ "$(tr ',' '\n' <<<"$TRAIN_SEEDS" | sort -u | wc -l)" -eq "$(tr ',' '\n' <<<"$TRAIN_SEEDS" | wc -l)" ] ||
    die_usage "TSRL_TRAIN_SEEDS lists a seed twice: '$TRAIN_SEEDS'"
fi
[[ $SCRATCH =~ ^[01]$ ]] || die_usage "TSRL_TRAIN_SCRATCH must be 0 or 1, not '$SCRATCH'"
# Learned methods of Table 2 also cloned from the Rollout planner (docs/methods.md §14, §17):
# "TSRL (rollout teacher)", ... beside each method's SFG clone.
LEARNED_METHODS="tsrl smore d2sn deco dyps"
TEACHER=${TSRL_TRAIN_TEACHER:-}
[[ $TEACHER =~ ^([a-z0-9]+(,[a-z0-9]+)*)?$ ]] ||
  die_usage "TSRL_TRAIN_TEACHER takes learned methods separated by commas (tsrl,dyps), not" \
    "$(printf '%q' "$TEACHER")"
for method in ${TEACHER//,/ }; do
  [[ " $LEARNED_METHODS " == *" $method "* ]] ||
    die_usage "TSRL_TRAIN_TEACHER: no learned method '$method' (${LEARNED_METHODS// /, })"
done
[ "$(tr ',' '\n' <<<"$TEACHER" | sort -u | wc -l)" -eq "$(tr ',' '\n' <<<"$TEACHER" | wc -l)" ] ||
  die_usage "TSRL_TRAIN_TEACHER names a method twice: '$TEACHER'"
TEACHER=${TEACHER//,/ }

BUILD_DIR=$(cd -- "$BUILD" 2>/dev/null && pwd) || die_usage "--build '$BUILD' is not a folder"
TSRL="$BUILD_DIR/tsrl"
[ -x "$TSRL" ] || die_usage "no tsrl binary in --build '$BUILD' (run make build)"
# tsrl refuses these in an --out (a Slurm script cannot hold them), so the sweeps would fail.
case $OUT in *\\*) die_usage "--out holds a backslash: '$OUT'" ;; esac
if [ $SLURM -eq 1 ]; then
  # Slurm reads % in --output as a pattern; the job scripts hold these paths unquoted.
  for path in "$OUT" "$ROOT" "$TSRL"; do
    [[ $path =~ ^[A-Za-z0-9._/+=@,-]+$ ]] ||
      die_usage "--slurm needs plain paths (letters, digits, . _ / + = @ , -): '$path'"
  done
fi
# --out is a new or empty folder, or one paper.sh made (it holds paper.yaml; .lock alone is left
# by a run stopped before it wrote one): paper.sh never writes into a folder of someone else's.
OUT_NAME=--out
[ $OUT_GIVEN -eq 1 ] || OUT_NAME="the default --out"
if [ -e "$OUT" ] || [ -L "$OUT" ]; then
  [ -d "$OUT" ] || die_usage "$OUT_NAME '$OUT' is not a folder"
  if [ ! -f "$OUT/paper.yaml" ]; then
    [ -r "$OUT" ] && [ -x "$OUT" ] || die_usage "$OUT_NAME '$OUT' cannot be read"
    foreign=$(find "$OUT" -mindepth 1 -maxdepth 1 ! -name .lock -printf "'%f' " | head -c 200) ||
      true  # head may close the pipe early
    [ -z "$foreign" ] ||
      die_usage "$OUT_NAME '$OUT' is not empty and holds no paper.sh run (no paper.yaml; it" \
        "holds $foreign): paper.sh writes only into a new or empty folder or one of its own" \
        "runs; choose another --out"
  fi
fi
mkdir -p -- "$OUT" 2>/dev/null || die_usage "$OUT_NAME '$OUT' cannot be made"
OUT=$(cd -- "$OUT" && pwd)
exec 9>"$OUT/.lock"
flock -n 9 || die_usage "$OUT is in use by another paper.sh"
# Jobs of an earlier --slurm still queued or running own their tasks: refuse to start others.
if [ -s "$OUT/slurm/jobs" ] && command -v squeue >/dev/null; then
  alive=$(squeue -h -o %A -j "$(paste -sd, "$OUT/slurm/jobs")" 2>/dev/null || true)
  [ -z "$alive" ] || die_usage "$OUT has Slurm jobs still queued or running ($(echo $alive));" \
    "wait for them or scancel them, then rerun"
fi
[ $DRY_RUN -eq 1 ] || rm -f "$OUT/slurm/jobs"

# One folder, one study: the budget and the training seeds it was started with. Its cities and
# scratch runs are those of every run in it so far: a later run may add a city or
# TSRL_TRAIN_SCRATCH=1 (the tables that fly the new runs are made again; paper.md gathers all).
STUDY="budget: $BUDGET"
[ -z "$TRAIN_SEEDS" ] || STUDY+="
train_seeds: $TRAIN_SEEDS"
FOLDER_CITIES=$CITIES
if [ -f "$OUT/paper.yaml" ]; then
  [ "$(grep -v -e '^cities: ' -e '^scratch: ' -e '^teacher: ' "$OUT/paper.yaml")" = "$STUDY" ] ||
    die_usage "$OUT holds a paper run with other settings ($OUT/paper.yaml:" \
      "$(tr '\n' ' ' <"$OUT/paper.yaml")); choose another --out"
  FOLDER_CITIES=$(sed -n 's/^cities: //p' "$OUT/paper.yaml")
  # They reach paper.md and the README: names as --cities takes them, or the record is refused.
  for city in $FOLDER_CITIES; do
    [[ $city =~ ^[a-z][a-z0-9_]*$ ]] ||
      die_usage "$OUT/paper.yaml: 'cities' holds '$city', not a city preset name"
  done
  for city in $CITIES; do
    [[ " $FOLDER_CITIES " == *" $city "* ]] || FOLDER_CITIES+=" $city"
  done
  if grep -qx 'scratch: true' "$OUT/paper.yaml" && [ "$SCRATCH" = 0 ]; then
    SCRATCH=1
    echo "paper.sh: $OUT has scratch runs: every city of this run gets them too" >&2
  fi
  # The folder's Rollout-taught methods, and this run's: every city gets them all.
  for method in $(sed -n 's/^teacher: //p' "$OUT/paper.yaml"); do
    [[ " $LEARNED_METHODS " == *" $method "* ]] ||
      die_usage "$OUT/paper.yaml: 'teacher' holds '$method', not a learned method"
    [[ " $TEACHER " == *" $method "* ]] || TEACHER+=" $method"
  done
  TEACHER=$(xargs <<<"$TEACHER")
fi
[ "$SCRATCH" = 0 ] || STUDY+="
scratch: true"
[ -z "$TEACHER" ] || STUDY+="
teacher: $TEACHER"
# Budget first, then cities, as paper_md.py reads them; a --dry-run leaves a record alone.
if [ $DRY_RUN -eq 0 ] || [ ! -f "$OUT/paper.yaml" ]; then
  { head -n 1 <<<"$STUDY"; echo "cities: $FOLDER_CITIES"; tail -n +2 <<<"$STUDY"; } \
    >"$OUT/paper.yaml.tmp"
  mv -f "$OUT/paper.yaml.tmp" "$OUT/paper.yaml"
fi

# ---------------------------------------------------------------------------------------------
# Budgets. Every tsrl command gets SET; evaluation sizes are separate flags.

SET=()
FLEETS=20,25,30
SEEDS=0,1,2
TUNE=()
if [ "$BUDGET" = smoke ]; then
  # A week per city (4 train, 1 val, 2 test days) with few orders and tasks; a few updates each.
  SET=(--set data.split=[4,1,2] --set data.orders_per_day=40 --set sensing.count=8
    --set low.train.total_steps=2000 --set low.train.val_seeds=1 --set low.train.eval_every=4
    --set high.train.total_steps=300 --set high.train.bc_decisions=200
    --set high.train.bc_epochs=1 --set high.train.val_seeds=1 --set high.train.eval_every=1
    --set rollout.candidates=2 --set rollout.samples=2)
  FLEETS=20,25
  SEEDS=0
  TUNE=(--seeds 1)
fi
# The headroom map's spec and its cell count (the smoke budget's is two cells of it).
HEADROOM_SPEC=$ROOT/experiments/sweeps/headroom.yaml
HEADROOM_CELLS=24
if [ "$BUDGET" = smoke ]; then
  HEADROOM_SPEC=$ROOT/experiments/sweeps/headroom-smoke.yaml
  HEADROOM_CELLS=2
fi
# city_set CITY: the smoke city's dates (a week inside the preset's range).
city_set() {
  [ "$BUDGET" = smoke ] || return 0
  case $1 in
    hangzhou) echo "--set city.start_date=2022-05-01 --set city.end_date=2022-05-07" ;;
    shanghai) echo "--set city.start_date=2022-08-01 --set city.end_date=2022-08-07" ;;
  esac
}

# ---------------------------------------------------------------------------------------------
# The task graph. task ID GROUP "DEPS" -- COMMAND... (further commands of the same task with
# `also ID -- COMMAND...`). Commands are written to DIR/tasks/ID.sh quoted for bash.

IDS=()
declare -A GROUP DEPS
task() {
  local id=$1 group=$2 deps=$3
  shift 4
  IDS+=("$id")
  GROUP[$id]=$group
  DEPS[$id]=$deps
  mkdir -p "$OUT/tasks"
  {
    echo "#!/usr/bin/env bash"
    echo "# paper.sh task $id (group $group; after: ${deps:-nothing})"
    echo "set -euo pipefail"
    echo "trap : INT TERM HUP  # wait for the running command, which gets the signal too"
    printf '%q ' "$@"
    echo
  } >"$OUT/tasks/$id.sh.tmp"
}
also() {
  local id=$1
  shift 2
  {
    printf '%q ' "$@"
    echo
  } >>"$OUT/tasks/$id.sh.tmp"
}


# sweep_tasks ID_PREFIX CELLS "DEPS" SWEEP_ARGS...: a sweep as tasks: its folder (prepared with
# --emit slurm, which writes nothing but the folder and its scripts), one task per cell, --collect.
# CELL_SEEDS="0,1,2" (set by the caller when the spec has those train_seeds) makes each cell's
# training runs tasks of their own (--cell C --train-seed S), so that they train side by side;
# the cell's task then evaluates them.
#
# REUSE="KEY SPEC_FILE" (set by the caller) makes each cell first link Table 2's TSRL when its grid
# value of KEY leaves the config as Table 2's (--reuse-if-same; with CELL_SEEDS a task of its own,
# <prefix>-<cell>-link, which the cell's training runs wait for); every cell checks, since the
# resolved configs are compared when the task runs.
sweep_tasks() {
  local prefix=$1 cells=$2 deps=$3 group=${1#*-} cell cell_ids=() values=() cell_deps reuse=()
  shift 3
  local folder=${*: -1}
  task "$prefix-prepare" "$group" "$deps" -- "$TSRL" sweep "$@" --emit slurm
  also "$prefix-prepare" -- bash "$SELF" --expect-cells "$folder" "$cells"
  if [ -n "${REUSE:-}" ]; then
    mapfile -t values < <(grid_values "${REUSE#* }" "${REUSE%% *}")
    [ ${#values[@]} -eq "$cells" ] || values=()  # not a one-key list: every cell trains
  fi
  for ((cell = 0; cell < cells; cell++)); do
    cell_deps="$prefix-prepare"
    [ ${#values[@]} -eq 0 ] || reuse=(bash "$SELF" --reuse-if-same \
      "$folder/$(printf 'cell-%04d' "$cell")" "$runs/tsrl" "$TSRL" "$data" "${TRAIN_SEEDS:--}" \
      "${REUSE%% *}=${values[$cell]}" "${C[@]}")
    if [ -n "${CELL_SEEDS:-}" ]; then
      if [ ${#reuse[@]} -gt 0 ]; then
        task "$prefix-$cell-link" "$group" "$prefix-prepare $TSRL_IDS" -- "${reuse[@]}"
        cell_deps="$prefix-$cell-link"
      fi
      seed_tasks "$prefix-$cell" "$group" "$cell_deps" "$TSRL" sweep "$@" --cell "$cell"
      task "$prefix-$cell" "$group" "$SEED_IDS" -- "$TSRL" sweep "$@" --cell "$cell" -q
    elif [ ${#reuse[@]} -gt 0 ]; then
      task "$prefix-$cell" "$group" "$prefix-prepare $TSRL_IDS" -- "${reuse[@]}"
      also "$prefix-$cell" -- "$TSRL" sweep "$@" --cell "$cell" -q
    else
      task "$prefix-$cell" "$group" "$prefix-prepare" -- "$TSRL" sweep "$@" --cell "$cell" -q
    fi
    cell_ids+=("$prefix-$cell")
  done
  task "$prefix-collect" "$group" "${cell_ids[*]}" -- "$TSRL" sweep "$@" --collect
}

# seed_tasks ID GROUP "DEPS" COMMAND...: a task ID-seed<S> per CELL_SEEDS seed that runs
# COMMAND --train-seed S -q (one training run of a sweep or ablation cell); SEED_IDS lists them.
seed_tasks() {
  local id=$1 group=$2 deps=$3 seed ids=()
  shift 3
  for seed in ${CELL_SEEDS//,/ }; do
    task "$id-seed$seed" "$group" "$deps" -- "$@" --train-seed "$seed" -q
    ids+=("$id-seed$seed")
  done
  SEED_IDS="${ids[*]}"
}

# grid_values SPEC_FILE KEY: the values of a spec's one-line grid list `  KEY: [a, b, c]`, one per line.
grid_values() {
  local key=${2//./\\.}
  sed -n "s/^  $key: \[\(.*\)\] *\$/\1/p" "$1" | tr ',' '\n' | sed 's/^ *//; s/ *$//'
}

# train_ids CITY NAME: the task ids of a method's training runs, one per TSRL_TRAIN_SEEDS seed
# (or one, as before, without them).
train_ids() {
  local seed
  if [ -z "$TRAIN_SEEDS" ]; then
    echo "$1-train-$2"
    return
  fi
  for seed in ${TRAIN_SEEDS//,/ }; do echo "$1-train-$2-seed$seed"; done
}

# train_tasks CITY NAME DIR [ARGS...]: a task per training run of `train-high ARGS` into DIR
# (one run) or DIR/seed-<s>; sets RUN_IDS (the tasks) and RUN_MODELS (--model DIR for each run).
train_tasks() {
  local city=$1 name=$2 dir=$3 seed
  shift 3
  RUN_IDS=()
  RUN_MODELS=()
  if [ -z "$TRAIN_SEEDS" ]; then
    train_task "$city-train-$name" "$dir" "$@"
    return
  fi
  for seed in ${TRAIN_SEEDS//,/ }; do
    train_task "$city-train-$name-seed$seed" "$dir/seed-$seed" "$@" --set "high.train.seed=$seed"
  done
}

# train_task ID OUT ARGS...: one training run (`train-high ARGS INPUTS`; no budget --set
# touches the seed), added to RUN_IDS and RUN_MODELS.
train_task() {
  local id=$1 out=$2
  shift 2
  task "$id" train "$city-low" -- "$TSRL" train-high "$@" "${INPUTS[@]}" --resume --out "$out"
  RUN_IDS+=("$id")
  RUN_MODELS+=(--model "$out")
}

# with_train_seeds SPEC: the sweep spec as paper.sh runs it: with TSRL_TRAIN_SEEDS, a copy in
# DIR/specs with `train_seeds` added (the spec's own cells, each over the runs).
with_train_seeds() {
  if [ -z "$TRAIN_SEEDS" ]; then
    echo "$1"
    return
  fi
  local copy="$OUT/specs/$(basename "$1")"
  mkdir -p "$OUT/specs"
  { cat "$1"; echo "train_seeds: [${TRAIN_SEEDS//,/, }]  # added by paper.sh (TSRL_TRAIN_SEEDS)"; } \
    >"$copy.tmp"
  mv -f "$copy.tmp" "$copy"
  echo "$copy"
}

T=(--threads 1)
REPORT_DEPS=()
for city in $CITIES; do
  base="$OUT/table2/$city"
  data="$base/data"
  runs="$base/runs"
  read -r -a CITY_SET <<<"$(city_set "$city")"
  C=("${SET[@]}" "${CITY_SET[@]}")
  INPUTS=(--data "$data" --low "$runs/low" "${C[@]}" "${T[@]}")
  EPISODES=(--uavs "$FLEETS" --seeds "$SEEDS")

  # The city, the best constant speeds, Stage I.
  task "$city-data" data "" -- "$TSRL" preprocess --synthetic --config "$city" "${C[@]}" \
    "${T[@]}" --out "$data"
  also "$city-data" -- "$TSRL" fetch-weather --synthetic "${C[@]}" "${T[@]}" --out "$data"
  task "$city-tuned" stage1 "$city-data" -- "$TSRL" tune-speed --data "$data" --uavs "$FLEETS" \
    "${TUNE[@]}" "${C[@]}" "${T[@]}" --out "$runs/tuned"
  task "$city-low" stage1 "$city-data" -- "$TSRL" train-low --data "$data" --resume "${C[@]}" \
    "${T[@]}" --out "$runs/low"

  # Stage II: TSRL and the learned baselines, each over the same Stage I (a task per training
  # run), and with TSRL_TRAIN_SCRATCH each from scratch too.
  ALL_TRAIN_IDS=()
  SCRATCH_MODELS=()
  for method in $LEARNED_METHODS; do
    train_tasks "$city" "$method" "$runs/$method" --method "$method"
    ALL_TRAIN_IDS+=("${RUN_IDS[@]}")
    if [ "$method" = tsrl ]; then
      TSRL_IDS="${RUN_IDS[*]}"
      TSRL_MODELS=("${RUN_MODELS[@]}")
    fi
    if [ "$SCRATCH" = 1 ]; then
      train_tasks "$city" "$method-scratch" "$runs/scratch/$method" --method "$method" \
        --set high.train.init=random
      ALL_TRAIN_IDS+=("${RUN_IDS[@]}")
      SCRATCH_MODELS+=("${RUN_MODELS[@]}")
    fi
    # Cloned from Rollout instead of SFG, with DAgger rounds; the planner's labels are shared
    # by the city's runs that ask the same questions (every method's first round, every seed).
    if [[ " $TEACHER " == *" $method "* ]]; then
      train_tasks "$city" "$method-teacher" "$runs/teacher/$method" --method "$method" \
        --set high.train.teacher=rollout --set high.train.dagger_rounds=2 \
        --teacher-memo "$OUT/cache/teacher-$city"
      ALL_TRAIN_IDS+=("${RUN_IDS[@]}")
      SCRATCH_MODELS+=("${RUN_MODELS[@]}")
    fi
  done
  TRAIN_SEED_ARGS=()
  [ -z "$TRAIN_SEEDS" ] || TRAIN_SEED_ARGS=(--train-seeds "$TRAIN_SEEDS")

  # The ablation (w/o SD, w/o SR trained; TSRL and w/o VS from Table 2's TSRL, linked) and Table 3.
  if wants ablate; then
    ablate=("$TSRL" ablate "${INPUTS[@]}" --model "$runs/tsrl" "${TRAIN_SEED_ARGS[@]}"
      "${EPISODES[@]}" --out "$OUT/ablate/$city")
    task "$city-ablate-prepare" ablate "$TSRL_IDS" -- "${ablate[@]}" --emit slurm
    # Cell 0 evaluates Table 2's TSRL, linked; cells 1 and 2 train (w/o SD, the longest, first),
    # with TSRL_TRAIN_SEEDS a task per training run.
    for cell in 1 2 0; do
      SEED_IDS="$city-ablate-prepare"
      [ -z "$TRAIN_SEEDS" ] || [ "$cell" = 0 ] || CELL_SEEDS=$TRAIN_SEEDS seed_tasks \
        "$city-ablate-$cell" ablate "$city-ablate-prepare" "${ablate[@]}" --cell "$cell"
      task "$city-ablate-$cell" ablate "$SEED_IDS" -- "${ablate[@]}" --cell "$cell" -q
    done
    task "$city-ablate-collect" ablate "$city-ablate-0 $city-ablate-1 $city-ablate-2" -- \
      "${ablate[@]}" --collect
    REPORT_DEPS+=("$city-ablate-collect")
  fi

  # The tables: SFG flown by each speed controller; the heuristics and TSRL with each; every
  # method with the learned controller and at v_max (Table 2); a traced day for the figures.
  eval=("$TSRL" eval --data "$data" --low "$runs/low" "${C[@]}" "${T[@]}")
  task "$city-eval-speed" eval "$city-low $city-tuned" -- "${eval[@]}" --baseline SFG \
    --speed max,tuned,learned --tuned "$runs/tuned" "${EPISODES[@]}" --out "$base/eval/speed"
  task "$city-eval-table2" eval "$TSRL_IDS $city-tuned" -- "${eval[@]}" \
    "${TSRL_MODELS[@]}" --baseline Random,SFG,DFG --speed max,tuned,learned \
    --tuned "$runs/tuned" "${EPISODES[@]}" --out "$base/eval/table2"
  task "$city-eval-full" eval "${ALL_TRAIN_IDS[*]}" -- \
    "${eval[@]}" --models "$runs" ${SCRATCH_MODELS[@]+"${SCRATCH_MODELS[@]}"} \
    --baseline Random,SFG,DFG,SMORE,D2SN,DECO,DyPS,TSRL,Rollout,Rollout-clairvoyant \
    --speed learned,max "${EPISODES[@]}" --out "$base/eval/full"
  task "$city-eval-traced" eval "$TSRL_IDS" -- "${eval[@]}" "${TSRL_MODELS[@]:0:2}" \
    --baseline SFG,DFG --uavs 20 --days 2 --seeds 0 --trace "$base/eval/trace" \
    --out "$base/eval/traced"
  REPORT_DEPS+=("$city-eval-speed" "$city-eval-table2" "$city-eval-full" "$city-eval-traced")
done
# The studies after Table 2 in the list, so a partial run has Table 2 first.
for city in $CITIES; do
  data="$OUT/table2/$city/data"
  read -r -a CITY_SET <<<"$(city_set "$city")"
  C=("${SET[@]}" "${CITY_SET[@]}")
  INPUTS=(--data "$data" --low "$OUT/table2/$city/runs/low" "${C[@]}" "${T[@]}")
  # Over Stage II keys (one task per cell), and the regime map (its own cities, both stages).
  runs="$OUT/table2/$city/runs"
  TSRL_IDS=$(train_ids "$city" tsrl | paste -sd' ')
  for study in lambda_shape:4:reward.lambda_shape k:5:sim.K; do
    IFS=: read -r name cells key <<<"$study"
    wants "$name" || continue
    spec=$(with_train_seeds "$ROOT/experiments/sweeps/$name.yaml")
    CELL_SEEDS=$TRAIN_SEEDS REUSE="$key $spec" sweep_tasks "$city-$name" "$cells" "$city-low" \
      --spec "$spec" "${INPUTS[@]}" --out "$OUT/sweeps/$name-$city"
    REPORT_DEPS+=("$city-$name-collect")
  done
  if wants regime; then
    sweep_tasks "$city-regime" 4 "" --spec "$ROOT/experiments/sweeps/regime.yaml" \
      --config "$city" "${C[@]}" "${T[@]}" --out "$OUT/sweeps/regime-$city"
    REPORT_DEPS+=("$city-regime-collect")
  fi
  # The headroom map: worlds of their own (a city and a Stage I per cell), no Stage II.
  if wants headroom; then
    sweep_tasks "$city-headroom" "$HEADROOM_CELLS" "" --spec "$HEADROOM_SPEC" --config "$city" \
      "${C[@]}" "${T[@]}" --out "$OUT/sweeps/headroom-$city"
    REPORT_DEPS+=("$city-headroom-collect")
  fi
done
# Every figure, then paper.md (which lists the figures and the time each part took).
task figures report "${REPORT_DEPS[*]}" -- bash "$ROOT/experiments/scripts/figures.sh" "$OUT"
task paper-md report "figures" -- /usr/bin/python3 "$ROOT/experiments/scripts/paper_md.py" "$OUT" \
  --studies "${STUDIES:-none}" --cities "${CITIES// /,}"
# The task scripts are paper.sh's, written from its options; DIR/tasks.sha256 holds the
# checksum of each as written. One edited since (by hand) is not overwritten: the run is refused.
WRITTEN_SUMS="$OUT/tasks.sha256"
for id in "${IDS[@]}"; do
  script="$OUT/tasks/$id.sh"
  [ -f "$script" ] && [ -f "$WRITTEN_SUMS" ] || continue
  written=$(awk -v name="$id.sh" '$2 == name { print $1 }' "$WRITTEN_SUMS")
  now=$(sha256sum <"$script" | cut -d' ' -f1)
  if [ -n "$written" ] && [ "$now" != "$written" ] &&
    [ "$now" != "$(sha256sum <"$script.tmp" | cut -d' ' -f1)" ]; then
    for other in "${IDS[@]}"; do rm -f -- "$OUT/tasks/$other.sh.tmp"; done
    die_usage "$script was edited since paper.sh wrote it; paper.sh writes its task scripts from" \
      "its options and would replace the edit: move the file away (paper.sh then writes it" \
      "again) or change paper.sh's options instead"
  fi
done
# Each script complete before it replaces the last one (a running Slurm task may read it).
for id in "${IDS[@]}"; do mv -f "$OUT/tasks/$id.sh.tmp" "$OUT/tasks/$id.sh"; done
{
  (cd "$OUT/tasks" && sha256sum -- "${IDS[@]/%/.sh}")
  # The scripts of the folder's other cities, written by an earlier run, keep their record.
  [ ! -f "$WRITTEN_SUMS" ] || printf '%s.sh\n' "${IDS[@]}" |
    awk 'NR == FNR { ours[$1] = 1; next } !($2 in ours)' - "$WRITTEN_SUMS"
} >"$WRITTEN_SUMS.tmp"
mv -f "$WRITTEN_SUMS.tmp" "$WRITTEN_SUMS"
# fresh ID: whether the task completed with the script it has now and so did every task it
# needs, as in make: a task after one that runs again runs again too (the eval that flies a new
# training run, the figures and paper.md after any new table).
declare -A FRESH
fresh() {
  local dep
  if [ -z "${FRESH[$1]:-}" ]; then
    FRESH[$1]=0
    if task_done "$OUT" "$1"; then
      FRESH[$1]=1
      for dep in ${DEPS[$1]}; do fresh "$dep" || { FRESH[$1]=0 && break; }; done
    fi
  fi
  [ "${FRESH[$1]}" = 1 ]
}
# The marks of the tasks that run again go, so that --run-task (Slurm) runs them too; a
# --dry-run only shows what would run.
for id in "${IDS[@]}"; do
  if ! fresh "$id" && [ $DRY_RUN -eq 0 ]; then rm -f "$OUT/done/$id"; fi
done

# ---------------------------------------------------------------------------------------------
# Running the graph locally: each task once the tasks it needs are done, JOBS at a time, in the
# order above (the long trainings are listed early).

# The running tasks (pid -> id); each runs in a process group of its own (set -m), so a signal
# reaches its tsrl once: forwarded by paper.sh, not also from the terminal.
declare -A TASK_OF

# record_session HOW: appends this invocation to DIR/sessions.tsv (start as Unix seconds, wall
# seconds, tasks finished, how it ended), so that a run done in several pieces has its total.
SESSION_START=$(date +%s)
SESSION_RAN=0
record_session() {
  printf '%s\t%s\t%s\t%s\n' "$SESSION_START" "$(($(date +%s) - SESSION_START))" "$SESSION_RAN" \
    "$1" >>"$OUT/sessions.tsv"
  rm -f -- "$OUT/session.running"
}

# DIR/session.running holds the running invocation's start, tasks finished and the time it was
# rewritten (after each task). An invocation killed without a chance to record itself (SIGKILL,
# a lost machine) leaves it behind; the next local one (the folder lock says the old one and its
# tasks are gone) records it from there, timed to its last sign of life: the newest of that
# time and of the last writes to its task logs and run folders' log.txt (a training writes a
# progress line to its log.txt every few seconds, -q or not).
# Best effort: a marker that cannot be written (full disk) does not stop the run.
mark_session() {
  { printf '%s\t%s\t%s\n' "$SESSION_START" "$SESSION_RAN" "$(date +%s)" \
      >"$OUT/session.running.tmp" &&
      mv -f -- "$OUT/session.running.tmp" "$OUT/session.running"; } 2>/dev/null || true
}
record_killed_session() {
  local marker=$OUT/session.running start ran last newest
  [ -f "$marker" ] || return 0
  IFS=$'\t' read -r start ran last <"$marker" || true
  if [[ $start =~ ^[0-9]+$ && $ran =~ ^[0-9]+$ && $last =~ ^[0-9]+$ ]] &&
    ! grep -q "^$start"$'\t' "$OUT/sessions.tsv" 2>/dev/null; then  # not recorded just before a kill
    newest=$(find "$OUT" \( -name '*.log' -o -name log.txt \) -newermt "@$start" \
      -printf '%T@\n' 2>/dev/null | sort -n | tail -n 1)
    newest=${newest%.*}
    [[ $newest =~ ^[0-9]+$ ]] && [ "$newest" -gt "$last" ] && last=$newest
    # Its tasks go on when only paper.sh itself is killed (each is a process group of its own,
    # holding the folder's lock until it ends) and finish after its last marker: timing.tsv,
    # which each task writes itself, counts them.
    local finished
    finished=$(awk -F'\t' -v start="$start" '$2 >= start { n++ } END { print n + 0 }' \
      "$OUT/timing.tsv" 2>/dev/null || echo 0)
    [ "$finished" -le "$ran" ] || ran=$finished
    printf '%s\t%s\t%s\t%s\n' "$start" "$((last > start ? last - start : 0))" "$ran" \
      "killed (no end recorded; timed to its last log line)" >>"$OUT/sessions.tsv"
  fi
  rm -f -- "$marker"
}

# on_signal SIGNAL STATUS: passes the signal to every running task, waits for them to mark
# their folders interrupted, and exits.
on_signal() {
  trap '' INT TERM HUP
  echo "paper.sh: $1: stopping the running tasks; rerun the same command to continue" >&2
  local pid
  for pid in "${!TASK_OF[@]}"; do kill -s "$1" -- "-$pid" 2>/dev/null || true; done
  wait || true
  record_session "stopped by SIG$1"
  exit "$2"
}

run_local() {
  local id dep ready status finished pending=() next=() running=0 failed=() blocked=0 ran=0
  local start=$SECONDS
  declare -A state
  export TSRL_PAPER_SESSION_START=$SESSION_START  # paper-md counts the invocation that runs it
  trap 'on_signal INT 130' INT  # before the marker: a signal from here on is "stopped by"
  trap 'on_signal TERM 143' TERM
  trap 'on_signal HUP 129' HUP
  record_killed_session
  mark_session
  for id in "${IDS[@]}"; do
    if fresh "$id"; then state[$id]=done; else pending+=("$id"); fi
  done
  echo "paper.sh: ${#IDS[@]} tasks, ${#pending[@]} to run ($((${#IDS[@]} - ${#pending[@]})) done" \
    "before), $JOBS at a time; logs in $OUT/logs" >&2
  set -m
  while :; do
    next=()
    for id in ${pending[@]+"${pending[@]}"}; do
      ready=1
      for dep in ${DEPS[$id]}; do
        case ${state[$dep]:-} in
          done) ;;
          failed | blocked) ready=-1 && break ;;
          *) ready=0 ;;
        esac
      done
      if [ $ready -eq -1 ]; then
        state[$id]=blocked
        blocked=$((blocked + 1))
      elif [ $ready -eq 1 ] && [ $running -lt "$JOBS" ]; then
        run_task "$OUT" "$id" &
        TASK_OF[$!]=$id
        state[$id]=running
        running=$((running + 1))
      else
        next+=("$id")
      fi
    done
    pending=(${next[@]+"${next[@]}"})
    [ $running -gt 0 ] || break
    if wait -n -p finished; then status=0; else status=$?; fi
    id=${TASK_OF[$finished]}
    unset "TASK_OF[$finished]"
    running=$((running - 1))
    ran=$((ran + 1))
    SESSION_RAN=$ran
    mark_session
    if [ $status -eq 0 ]; then
      state[$id]=done
      echo "paper.sh: [$ran] done $id ($(task_seconds "$id") s, $((SECONDS - start)) s in)" >&2
    else
      state[$id]=failed
      failed+=("$id")
      echo "paper.sh: [$ran] FAILED $id (exit $status): $OUT/logs/$id.log" >&2
      tail -n 5 "$OUT/logs/$id.log" | sed 's/^/    /' >&2
    fi
  done
  trap - INT TERM HUP
  set +m
  echo "paper.sh: $ran tasks ran in $((SECONDS - start)) s wall" >&2
  if [ ${#failed[@]} -gt 0 ] || [ ${#pending[@]} -gt 0 ]; then
    record_session failed
  else
    record_session done
  fi
  if [ ${#pending[@]} -gt 0 ]; then
    echo "paper.sh: ${#pending[@]} tasks could not start (${pending[*]}): a dependency names" \
      "no task" >&2
    return 1
  fi
  if [ ${#failed[@]} -gt 0 ]; then
    echo "paper.sh: ${#failed[@]} failed (${failed[*]}), $blocked not run because of them;" \
      "fix and rerun the same command (done tasks are skipped)" >&2
    return 1
  fi
  echo "paper.sh: every table and figure: $OUT/paper.md" >&2
}

# task_seconds ID: the last recorded time of a task.
task_seconds() {
  awk -F'\t' -v id="$1" '$1 == id { s = $3 } END { print s }' "$OUT/timing.tsv"
}

# ---------------------------------------------------------------------------------------------
# On Slurm: one array per group and depth (a task's depth is one more than its deepest need),
# afterok on the arrays holding what it needs; tasks already done are left out.

run_slurm() {
  local id dep depth key keys=() job deps
  declare -A level array_of ids_of job_of
  for id in "${IDS[@]}"; do
    depth=0
    for dep in ${DEPS[$id]}; do
      [ $((level[$dep] + 1)) -le $depth ] || depth=$((level[$dep] + 1))
    done
    level[$id]=$depth
    fresh "$id" && continue
    key="$(printf '%02d' "$depth")-${GROUP[$id]}"
    [ -n "${ids_of[$key]:-}" ] || keys+=("$key")
    ids_of[$key]+="$id "
    array_of[$id]=$key
  done
  mkdir -p "$OUT/slurm" "$OUT/logs"
  [ ${#keys[@]} -eq 0 ] || mapfile -t keys < <(printf '%s\n' "${keys[@]}" | sort)
  for key in ${keys[@]+"${keys[@]}"}; do
    local -a members=(${ids_of[$key]})
    local script="$OUT/slurm/$key.sbatch"
    {
      echo "#!/bin/bash"
      echo "# Written by experiments/scripts/paper.sh: tasks ${members[*]}"
      echo "#SBATCH --job-name=tsrl-paper-$key"
      echo "#SBATCH --array=0-$((${#members[@]} - 1))"
      echo "#SBATCH --ntasks=1"
      echo "#SBATCH --cpus-per-task=1"
      echo "#SBATCH --output=$OUT/logs/slurm-$key-%a.log"
      echo "#SBATCH --chdir=$ROOT"
      echo "ids=(${members[*]})"
      echo "exec bash $SELF --run-task $OUT \"\${ids[\$SLURM_ARRAY_TASK_ID]}\""
    } >"$script"
    deps=()
    for id in "${members[@]}"; do
      for dep in ${DEPS[$id]}; do
        [ -n "${array_of[$dep]:-}" ] && deps+=("${job_of[${array_of[$dep]}]}")
      done
    done
    local -a command=(sbatch --parsable --kill-on-invalid-dep=yes
      ${SBATCH_ARGS[@]+"${SBATCH_ARGS[@]}"})
    if [ ${#deps[@]} -gt 0 ]; then
      command+=("--dependency=afterok:$(printf '%s\n' "${deps[@]}" | sort -u | paste -sd:)")
    fi
    command+=("$script")
    if [ $DRY_RUN -eq 1 ]; then
      job="<$key>"
      printf '%q ' "${command[@]}"
      echo
    else
      if ! job=$("${command[@]}") || [[ ! ${job%%;*} =~ ^[0-9]+$ ]]; then
        echo "paper.sh: sbatch refused $script${job:+ ($job)}" >&2
        [ ! -s "$OUT/slurm/jobs" ] || echo "paper.sh: submitted before it:" \
          "$(paste -sd' ' "$OUT/slurm/jobs"); scancel them or let them run, then rerun" >&2
        return 1
      fi
      job=${job%%;*}
      echo "$job" >>"$OUT/slurm/jobs"
      echo "paper.sh: submitted $key (${#members[@]} tasks) as job $job" >&2
    fi
    job_of[$key]=$job
  done
  [ ${#keys[@]} -gt 0 ] || echo "paper.sh: every task is done: $OUT/paper.md" >&2
  [ $DRY_RUN -eq 1 ] || [ ${#keys[@]} -eq 0 ] ||
    echo "paper.sh: when the last job ends, $OUT/paper.md has every table; rerun to resubmit" \
      "what failed" >&2
}

if [ $SLURM -eq 1 ]; then run_slurm; else run_local; fi
