#!/usr/bin/env bash
# A stand-in for build/tsrl in the paper.sh tests: it records each command line in $STUB_LOG,
# makes the cell folders a sweep or ablation's --emit slurm would (so paper.sh's cell count
# check passes), prints a config unlike any other and writes one for a train-high, fails a command that matches $STUB_FAIL (an extended regex), and runs a
# command matching $STUB_SLOW for $STUB_SLEEP seconds, recording a SIGTERM, SIGINT or SIGHUP it gets.
args="$*"
echo "$$ $args" >>"$STUB_LOG"
out=
spec=
while [ $# -gt 0 ]; do
  case $1 in
    --out) out=$2; shift ;;
    --spec) spec=$(basename "$2" .yaml) ;;
  esac
  shift
done
case ${args%% *} in
  config) echo "config of: $args" ;;  # no two command lines resolve alike
  train-high) mkdir -p "$out" && echo "trained: $args" >"$out/config.yaml" ;;
esac
if [[ $args == *"--emit slurm"* ]]; then
  case $spec in
    lambda_shape | regime) cells=4 ;;
    k) cells=5 ;;
    headroom) cells=24 ;;
    headroom-smoke) cells=2 ;;
    *) cells=3 ;;
  esac
  for ((i = 0; i < cells; i++)); do mkdir -p "$out/cell-$(printf %04d $i)"; done
fi
if [ -n "${STUB_FAIL:-}" ] && [[ $args =~ $STUB_FAIL ]]; then
  echo "stub: failing as asked" >&2
  exit 1
fi
if [ -n "${STUB_SLOW:-}" ] && [[ $args =~ $STUB_SLOW ]]; then
  trap 'echo "$$ got TERM" >>"$STUB_LOG"; exit 143' TERM
  trap 'echo "$$ got INT" >>"$STUB_LOG"; exit 130' INT
  trap 'echo "$$ got HUP" >>"$STUB_LOG"; exit 129' HUP
  for ((i = 0; i < ${STUB_SLEEP:-30} * 10; i++)); do
    sleep 0.1
    # A progress line a second, as a training writes one every few seconds.
    [ -z "${STUB_PROGRESS:-}" ] || ((i % 10 != 9)) || echo "stub: $(((i + 1) / 10)) s" >&2
  done
fi
exit 0
