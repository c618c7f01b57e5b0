#!/usr/bin/env bash
# Path attacks: an output that names an input (exactly, through "./", "d/..", a symlink or a hard
# link), two outputs that name one file, a manifest that is an input or an output. Every tool must
# refuse before it writes anything, name both paths, and leave the input byte for byte as it was.
# Usage: path_attacks.sh BIN_DIR
set -u
bin=$(cd "$1" && pwd)
work=$(mktemp -d "${TMPDIR:-/tmp}/navidrive_path_attacks.XXXXXX")
trap 'rm -rf "$work"' EXIT
cd "$work" || exit 1

failures=0 attacks=0
fail() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }
hash_of() { sha256sum "$1" 2>/dev/null | cut -d' ' -f1; }

# expect_refused "what" FILE PATTERN -- COMMAND...: COMMAND exits non-zero, its stderr matches
# PATTERN (grep -E), and FILE keeps its bytes.
expect_refused() {
  local what=$1 file=$2 pattern=$3
  shift 4
  attacks=$((attacks + 1))
  local before rc=0
  restore
  before=$(hash_of "$file")
  "$@" > out.log 2> err.log || rc=$?
  if [ "$rc" -eq 0 ]; then fail "$what: exit 0"; fi
  if [ "$(hash_of "$file")" != "$before" ]; then fail "$what: $file was changed"; fi
  if ! grep -Eq -- "$pattern" err.log; then fail "$what: stderr lacks /$pattern/: $(tail -n 3 err.log)"; fi
}

# Inputs: a small dataroot and its clips, commands, reasons, actions.
"$bin/nusc-synth" -q --out root --scenes 2 --images 0 --seed 3 || exit 1
"$bin/nusc-slice" -q --dataroot root --version v1.0-mini --out clips.arrow || exit 1
"$bin/command-labeler" -q --clips clips.arrow --out commands.arrow || exit 1
"$bin/navi-gen" -q --clips clips.arrow --out reasons.arrow || exit 1
"$bin/action-fit" -q --clips clips.arrow --out actions.arrow || exit 1
"$bin/action-fit" -q integrate --actions actions.arrow --clips clips.arrow --out predictions.arrow || exit 1
mkdir -p sub orig && cp clips.arrow commands.arrow reasons.arrow actions.arrow predictions.arrow orig/
# An attack that succeeds destroys its input: every attack starts from the pristine files.
restore() {
  cp orig/*.arrow .
  echo payload > in.txt
  rm -f link.arrow hard.arrow
  ln -s clips.arrow link.arrow
  ln clips.arrow hard.arrow
}

same='is the same file as'
for alias in clips.arrow ./clips.arrow sub/../clips.arrow link.arrow hard.arrow "$work/clips.arrow"; do
  expect_refused "command-labeler --out $alias" clips.arrow "--out $alias $same --clips clips.arrow" -- \
    "$bin/command-labeler" --clips clips.arrow --out "$alias"
  expect_refused "navi-gen --out $alias" clips.arrow "--out $alias $same --clips clips.arrow" -- \
    "$bin/navi-gen" --clips clips.arrow --out "$alias"
  expect_refused "action-fit --out $alias" clips.arrow "--out $alias $same --clips clips.arrow" -- \
    "$bin/action-fit" --clips clips.arrow --out "$alias"
  expect_refused "action-fit integrate --out $alias" clips.arrow "--out $alias $same --clips clips.arrow" -- \
    "$bin/action-fit" integrate --actions actions.arrow --clips clips.arrow --out "$alias"
  expect_refused "driver-sft predict --out $alias" clips.arrow "--out $alias $same --clips clips.arrow" -- \
    "$bin/driver-sft" predict --model nomodel --clips clips.arrow --out "$alias"
  expect_refused "shard cat --out $alias" clips.arrow "--out $alias $same" -- \
    "$bin/shard" cat --out "$alias" clips.arrow
done
expect_refused "navi-gen --out = --commands" commands.arrow "--out ./commands.arrow $same --commands" -- \
  "$bin/navi-gen" --clips clips.arrow --commands commands.arrow --out ./commands.arrow
expect_refused "navi-gen score --json = --reasons" reasons.arrow "--json reasons.arrow $same --reasons" -- \
  "$bin/navi-gen" score --reasons reasons.arrow --commands commands.arrow --json reasons.arrow
expect_refused "action-fit integrate --out = --actions" actions.arrow "--out ./actions.arrow $same --actions" -- \
  "$bin/action-fit" integrate --actions actions.arrow --clips clips.arrow --out ./actions.arrow

# nusc-slice: its two outputs are one file; export-navidrive onto an input.
"$bin/nusc-slice" -q --dataroot root --version v1.0-mini --out x.arrow || exit 1
expect_refused "nusc-slice --navidrive-jsonl = --out" x.arrow "--navidrive-jsonl ./x.arrow $same --out x.arrow" -- \
  "$bin/nusc-slice" --dataroot root --version v1.0-mini --out x.arrow --navidrive-jsonl ./x.arrow
expect_refused "nusc-slice export-navidrive --out = --reasons" reasons.arrow "--out ./reasons.arrow $same --reasons" -- \
  "$bin/nusc-slice" export-navidrive --clips clips.arrow --reasons reasons.arrow --out ./reasons.arrow

# driver-sft: train onto an input or a directory holding one, score, export, split collisions.
expect_refused "driver-sft train --out = --commands" commands.arrow "--out ./commands.arrow $same --commands" -- \
  "$bin/driver-sft" train --clips clips.arrow --commands commands.arrow --reasons reasons.arrow --preset tiny \
  --out ./commands.arrow
mkdir -p run && cp clips.arrow commands.arrow run/
expect_refused "driver-sft train --out DIR holding --clips" run/clips.arrow "--out run contains --clips run/clips.arrow" -- \
  "$bin/driver-sft" train --clips run/clips.arrow --commands run/commands.arrow --no-reason --preset tiny --out run
expect_refused "driver-sft score --out = --predictions" predictions.arrow "--out ./predictions.arrow $same" -- \
  "$bin/driver-sft" score --clips clips.arrow --predictions predictions.arrow --out ./predictions.arrow
expect_refused "driver-sft export --out = --reasons" reasons.arrow "--out ./reasons.arrow $same --reasons" -- \
  "$bin/driver-sft" export --clips clips.arrow --commands commands.arrow --reasons reasons.arrow --out ./reasons.arrow
mkdir -p a b && cp clips.arrow a/c.arrow && cp clips.arrow b/c.arrow
expect_refused "driver-sft split: two outputs named train_c.arrow" a/c.arrow "one output would replace the other" -- \
  "$bin/driver-sft" split a/c.arrow b/c.arrow --out-dir splits --val-scenes 1
cp clips.arrow run/s.arrow && cp clips.arrow run/train_s.arrow
expect_refused "driver-sft split onto its input" run/train_s.arrow "$same shard run/train_s.arrow" -- \
  "$bin/driver-sft" split run/s.arrow run/train_s.arrow --out-dir run --val-scenes 1

# eval-l2: the report directory holds an input; import-paper onto its input.
mkdir -p report && cp clips.arrow report/clips.arrow
expect_refused "eval-l2 --out DIR holding --clips" report/clips.arrow "--out report contains --clips report/clips.arrow" -- \
  "$bin/eval-l2" --clips report/clips.arrow --baseline cv --no-figures --out report
echo '{"token": "t", "gt_waypoints": [[1, 0]], "predicted_output": [[1, 0]]}' > paper.jsonl
expect_refused "eval-l2 import-paper --out = file" paper.jsonl "--out ./paper.jsonl $same file paper.jsonl" -- \
  "$bin/eval-l2" import-paper paper.jsonl --out ./paper.jsonl

# navi-stage: the manifest is an input (deleted before the run) or an output (overwritten after).
restore
expect_refused "navi-stage --manifest = --in" in.txt "--manifest ./in.txt $same --in in.txt" -- \
  "$bin/navi-stage" --manifest ./in.txt --in in.txt --out o.txt -- /bin/sh -c 'cp in.txt o.txt'
cp in.txt o.txt
expect_refused "navi-stage --manifest = --out" o.txt "--manifest o.txt $same --out ./o.txt" -- \
  "$bin/navi-stage" --manifest o.txt --in in.txt --out ./o.txt -- /bin/sh -c 'cp in.txt o.txt'
# A manifest whose directory is missing: refused before the command runs (it would leave no manifest).
attacks=$((attacks + 1))
rm -f ran.txt
if "$bin/navi-stage" --manifest nodir/m.json --in in.txt --out ran.txt -- /bin/sh -c 'echo x > ran.txt' 2> err.log; then
  fail "navi-stage with a missing manifest directory: exit 0"
fi
[ -e ran.txt ] && fail "navi-stage with a missing manifest directory ran the command"
grep -q "nodir does not exist" err.log || fail "navi-stage missing manifest dir: $(tail -n 2 err.log)"

echo "path attacks: $attacks tried, $failures failed"
[ "$failures" -eq 0 ]
