#!/bin/sh
# Training tokens/s of two driver-sft builds (or two --step settings of one) side by side on the
# action recipe's data and flags (bench/traj_recipe.sh, one thread), REPS interleaved repetitions
# of STEPS optimizer steps each (no validation), then per side the median and the range, and
# the ratio of the medians (B / A).
#   [REPS=5] [STEPS=100] [FLAGS_A=...] [FLAGS_B=...] bench/train_speed.sh BIN_A BIN_B SPLIT_DIR
# SPLIT_DIR: a traj_recipe.sh output's split/ (train_clips / train_commands / train_actions).
# FLAGS_A / FLAGS_B: extra train flags of one side, e.g. FLAGS_A="--step reference" with the same
# BIN twice compares the fast step with torch's autograd in one build. One run at a time, so the
# sides never share the machine; run it on an otherwise idle machine.
set -eu
A=$(cd "$1" && pwd); B=$(cd "$2" && pwd); SPLIT=$(cd "$3" && pwd)
REPS=${REPS:-5}
STEPS=${STEPS:-100}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
. "$(dirname "$0")/recipe_flags.sh"
LM="$RECIPE_LM --target actions --epochs 1 --seed 0"
one() {  # side bin flags -> tokens/s
  # each rep a fresh run (train refuses a directory holding one; an older build has no --overwrite)
  rm -rf "${work:?}/$1"
  # shellcheck disable=SC2086
  "$2/driver-sft" -q train --clips "$SPLIT/train_clips.arrow" --commands "$SPLIT/train_commands.arrow" \
    --actions "$SPLIT/train_actions.arrow" $LM --max-steps "$STEPS" $3 --out "$work/$1" > "$work/$1.json"
  sed -n 's/.*"tokens_per_s": \([0-9.]*\).*/\1/p' "$work/$1.json"
}
echo "load: $(cut -d' ' -f1-3 /proc/loadavg); $REPS x $STEPS steps per side, interleaved"
i=1
while [ "$i" -le "$REPS" ]; do
  ta=$(one a "$A" "${FLAGS_A:-}")
  tb=$(one b "$B" "${FLAGS_B:-}")
  echo "$ta" >> "$work/a.all"
  echo "$tb" >> "$work/b.all"
  echo "rep $i: A $ta  B $tb tokens/s"
  i=$((i + 1))
done
stats() { sort -n "$1" | awk '{ v[NR] = $1 } END { m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2;
  printf "%.0f %.0f %.0f\n", m, v[1], v[NR] }'; }
set -- $(stats "$work/a.all") $(stats "$work/b.all")
echo "A ($A ${FLAGS_A:-}): median $1 tokens/s, range $2 - $3"
echo "B ($B ${FLAGS_B:-}): median $4 tokens/s, range $5 - $6"
awk -v a="$1" -v b="$4" 'BEGIN { printf "B / A: %.2fx\n", b / a }'
