#!/bin/sh
# The action-target recipe (docs/driver.md) on the 700 real train scenes, end to end, with the wall time
# of every stage and of the whole: slice, label, split (100 hold-out scenes, seed 1), the two
# action fits, the 8-epoch Driver trained with each of SEEDS at once (one core each), the
# ego-MLP, both predictions (the Driver's: the ensemble of the seeds' models, 256 samples per
# clip pooled) and eval-l2 with the paired comparison of the single trajectories.
#   [SEEDS="0 1"] bench/traj_recipe.sh [BIN] [OUT]   (BIN: build/bin; OUT: a new directory,
#   default traj-recipe; SEEDS="0": one model, its 256 samples alone)
# Needs ../shared/data/nuscenes-traj-train (ego poses of the trainval scenes).
set -eu
HERE=$(cd "$(dirname "$0")" && pwd)
BIN=$(cd "${1:-build/bin}" && pwd)
OUT=${2:-traj-recipe}
DATA=$(cd "$(dirname "$0")/../../shared/data/nuscenes-traj-train" 2>/dev/null && pwd) ||
  { echo "traj_recipe: ../shared/data/nuscenes-traj-train is not there" >&2; exit 2; }
mkdir -p "$OUT" && cd "$OUT"
# The machine's speed of the day beside the times: one thread's fp32 2048^3 product (the same
# kind of machine has measured 180 to 270 GFLOP/s on different days).
if [ -x "$BIN/driver_bench" ]; then
  peak=$(OPENBLAS_NUM_THREADS=1 NAVIDRIVE_THREADS=1 "$BIN/driver_bench" --benchmark_filter="BM_MatmulPeak/2048" \
    --benchmark_format=console 2>/dev/null | sed -n 's/.*gflops=\([0-9.]*\).*/\1/p')
  echo "machine: fp32 matmul peak ${peak:-?} GFLOP/s (one thread); load $(cut -d' ' -f1-3 /proc/loadavg)"
fi
start=$(date +%s)
SEEDS=${SEEDS:-0 1}
stage() {  # name command...
  s_name=$1
  shift
  s0=$(date +%s)
  "$@" > "$s_name.log" 2>&1 || { echo "traj_recipe: $s_name failed (see $OUT/$s_name.log)" >&2; tail -5 "$s_name.log" >&2; exit 1; }
  awk -v n="$s_name" -v s="$(($(date +%s) - s0))" 'BEGIN { printf "%-14s %6.1f min\n", n, s / 60 }'
}
. "$HERE/recipe_flags.sh"
LM="$RECIPE_VAL $RECIPE_LM"
stage slice "$BIN/nusc-slice" --dataroot "$DATA" --version v1.0-trainval --split train --drop-heading-jumps \
  --out clips.arrow
stage label "$BIN/command-labeler" --clips clips.arrow --out commands.arrow
stage split "$BIN/driver-sft" split clips.arrow commands.arrow --val-scenes 100 --seed 1 --out-dir split
stage fit-train "$BIN/action-fit" --clips split/train_clips.arrow --out split/train_actions.arrow
stage fit-val "$BIN/action-fit" --clips split/val_clips.arrow --out split/val_actions.arrow
train_seeds() {  # every seed's model at once, each on one core: traj-act-sSEED, log train-sSEED.log
  for seed in $SEEDS; do
    # shellcheck disable=SC2086
    "$BIN/driver-sft" train --clips split/train_clips.arrow --commands split/train_commands.arrow $LM \
      --target actions --actions split/train_actions.arrow --val-actions split/val_actions.arrow --epochs 8 \
      --seed "$seed" --overwrite --out "traj-act-s$seed" > "train-s$seed.log" 2>&1 &
    pids="${pids:-} $!"
  done
  failed=0
  for pid in $pids; do wait "$pid" || failed=1; done
  [ "$failed" = 0 ] || { tail -3 train-s*.log; return 1; }
}
MODELS=
for seed in $SEEDS; do MODELS="$MODELS --model traj-act-s$seed"; done
stage train train_seeds
stage train-mlp "$BIN/driver-sft" train --clips split/train_clips.arrow --commands split/train_commands.arrow \
  --no-reason --model mlp --epochs 30 --batch-size 32 --grad-accum 1 --lr 2e-3 --threads 1 --overwrite --out traj-mlp
stage predict-mlp "$BIN/driver-sft" predict --model traj-mlp --clips split/val_clips.arrow \
  --commands split/val_commands.arrow --out mlp.arrow
# shellcheck disable=SC2086
stage predict "$BIN/driver-sft" predict $MODELS --clips split/val_clips.arrow \
  --commands split/val_commands.arrow --k 6 --samples 256 --temperature 1 --top-p 1 --max-step-m 25 --out pred-act.arrow
stage eval "$BIN/eval-l2" --clips split/val_clips.arrow --commands split/val_commands.arrow \
  --predictions pred-act.arrow --predictions mlp.arrow --out report
awk -v s="$(($(date +%s) - start))" 'BEGIN { printf "%-14s %6.1f min\n", "whole", s / 60 }'
grep -E '^\| (pred-act|mlp)' report/report.md | head -8
