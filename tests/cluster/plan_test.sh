#!/usr/bin/env bash
# What EXECUTOR=slurm plans (make -n, no cluster needed): every stage goes through
# pipelines/slurm_stage.sh with the same navi-stage command a local run runs; sharded parts are
# queued (part) for their merge's array job (merge); the Slurm variables become sbatch arguments,
# the GPU request only for its tool's jobs; an unknown EXECUTOR is refused by name.
# Usage: plan_test.sh SOURCE_DIR
set -euo pipefail
src=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
mkdir -p "$work/dataroot/v1.0-mini" && touch "$work/dataroot/v1.0-mini/scene.json"
plan() {  # plan make-args...: make -n of nuscenes.mk in $work, output in $work/plan.log
  (cd "$work" && make -n -f "$src/pipelines/nuscenes.mk" BIN=bin OUT=out DATAROOT=dataroot "$@" > plan.log 2>&1)
}
# stage NAME: $cmd becomes the planned command of stage NAME (make -n prints one line per recipe).
stage() { cmd=$(grep -- "--name $1 " "$work/plan.log") || fail "no stage $1 planned: $(head -3 "$work/plan.log")"; }

plan all
stage train; local_train=$cmd
plan EXECUTOR=slurm SHARDS=2 SLURM_PARTITION=batch SLURM_TIME=01:00:00 SLURM_GRES_NAVI=gpu:1 \
  SLURM_GRES_DRIVER=gpu:2 SLURM_FLAGS=--qos=low SLURM_FLAGS_driver-sft=--time=12:00:00 all
stage train; slurm_train=$cmd
[ "${slurm_train#* -- }" = "$local_train" ] || \
  fail "the Slurm job runs another command than the local stage:
  local: $local_train
  slurm: $slurm_train"
[[ $slurm_train == *"slurm_stage.sh run --logs out/slurm-logs "* ]] || fail "train is not submitted: $slurm_train"
for a in --partition=batch --time=01:00:00 --gres=gpu:2 --qos=low --time=12:00:00; do
  [[ $slurm_train == *"--sbatch $a "* ]] || fail "train's job lacks $a: $slurm_train"
done
stage navi-val-1
[[ $cmd == *"slurm_stage.sh part "*"--sbatch --gres=gpu:1 "*"--queue out/slurm-logs/queue/out+val+parts+reasons.1.arrow "* ]] || \
  fail "navi-val-1 is not queued with its GPU: $cmd"
stage merge-reasons-val
[[ $cmd == *"slurm_stage.sh merge "*"--queue out/slurm-logs/queue/out+val+parts+reasons.0.arrow --queue out/slurm-logs/queue/out+val+parts+reasons.1.arrow "* ]] || \
  fail "merge-reasons-val does not collect its parts: $cmd"
for s in slice-val actions-train-0 merge-reasons-val eval; do
  stage "$s"
  [[ $cmd == *"--gres"* ]] && fail "$s asks for a GPU: $cmd"
  [[ $cmd == *"--time=12:00:00"* ]] && fail "$s has driver-sft's flags: $cmd"
done
echo "planned: every stage through slurm_stage.sh with the local command; parts queued for their merge; sbatch arguments per tool"

if plan EXECUTOR=pbs all; then fail "EXECUTOR=pbs was accepted"; fi
grep -q "EXECUTOR=pbs is not a known choice; expected one of: local slurm" "$work/plan.log" || fail "EXECUTOR=pbs: $(cat "$work/plan.log")"
echo "refused: $(grep -o 'EXECUTOR=pbs.*' "$work/plan.log")"
