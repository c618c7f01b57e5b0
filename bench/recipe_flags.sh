# The action recipe's Driver flags (docs/driver.md), sourced by the benches that train it
# (traj_recipe.sh, compare_builds_recipe.sh, train_speed.sh) so that they train one model.
RECIPE_LM="--no-reason --width 128 --layers 4 --heads 4 --vocab-size 768 --batch-size 16 --grad-accum 1
  --lr 1.5e-3 --threads 1"
RECIPE_VAL="--val-clips split/val_clips.arrow --val-commands split/val_commands.arrow"
