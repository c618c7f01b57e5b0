#!/bin/sh
# Two builds side by side on the action recipe's hold-out: the same slice, labels, split (100
# scenes, seed 1, written by build A) and fits, then per build and seed the Driver (the recipe's
# flags, EPOCHS epochs) and the ego-MLP, their predictions, and one eval-l2 report over all of
# them, whose paired bootstraps compare the builds seed by seed and the seeds build by build.
#   bench/compare_builds_recipe.sh BIN_A BIN_B OUT          # SEEDS="0 1" EPOCHS=2 by default
# The two trainings of one seed run at once, one core each. About 35 min on 2 cores at 2 epochs.
set -eu
HERE=$(cd "$(dirname "$0")" && pwd)
A=$(cd "$1" && pwd); B=$(cd "$2" && pwd); OUT=$3
DATA=$(cd "$(dirname "$0")/../../shared/data/nuscenes-traj-train" 2>/dev/null && pwd) ||
  { echo "compare_builds_recipe: ../shared/data/nuscenes-traj-train is not there" >&2; exit 2; }
SEEDS=${SEEDS:-0 1}
EPOCHS=${EPOCHS:-2}
mkdir -p "$OUT" && cd "$OUT"
"$A/nusc-slice" -q --dataroot "$DATA" --version v1.0-trainval --split train --drop-heading-jumps --out clips.arrow
"$A/command-labeler" -q --clips clips.arrow --out commands.arrow
"$A/driver-sft" -q split clips.arrow commands.arrow --val-scenes 100 --seed 1 --out-dir split
"$A/action-fit" -q --clips split/train_clips.arrow --out split/train_actions.arrow
"$A/action-fit" -q --clips split/val_clips.arrow --out split/val_actions.arrow
. "$HERE/recipe_flags.sh"
LM="$RECIPE_VAL $RECIPE_LM"
PREDS=
for seed in $SEEDS; do
  for build in a b; do
    bin=$A; [ $build = b ] && bin=$B
    # a rerun retrains (train refuses a directory holding a run; an older build has no --overwrite)
    rm -rf "lm-$build-s$seed" "mlp-$build-s$seed"
    # shellcheck disable=SC2086
    "$bin/driver-sft" train --clips split/train_clips.arrow --commands split/train_commands.arrow $LM \
      --target actions --actions split/train_actions.arrow --val-actions split/val_actions.arrow \
      --epochs "$EPOCHS" --seed "$seed" --out "lm-$build-s$seed" > "train-$build-s$seed.log" 2>&1 &
  done
  wait
  for build in a b; do
    bin=$A; [ $build = b ] && bin=$B
    "$bin/driver-sft" -q train --clips split/train_clips.arrow --commands split/train_commands.arrow --no-reason \
      --model mlp --epochs 30 --batch-size 32 --grad-accum 1 --lr 2e-3 --threads 1 --seed "$seed" \
      --out "mlp-$build-s$seed" > /dev/null
    "$bin/driver-sft" -q predict --model "mlp-$build-s$seed" --clips split/val_clips.arrow \
      --commands split/val_commands.arrow --out "mlp-$build-s$seed.arrow" > /dev/null
    "$bin/driver-sft" -q predict --model "lm-$build-s$seed" --clips split/val_clips.arrow \
      --commands split/val_commands.arrow --k 6 --samples 64 --temperature 1 --top-p 1 --max-step-m 25 \
      --out "lm-$build-s$seed.arrow" > /dev/null
    PREDS="$PREDS --predictions lm-$build-s$seed.arrow --predictions mlp-$build-s$seed.arrow"
  done
done
# shellcheck disable=SC2086
"$B/eval-l2" -q --clips split/val_clips.arrow --commands split/val_commands.arrow $PREDS --out report
grep -E '^\| (lm|mlp)-' report/report.md | head -40
