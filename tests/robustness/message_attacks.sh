#!/usr/bin/env bash
# Message attacks: a failure must say its real cause (exit 1 with the tool's name and the file it is
# about, or a usage error that names the flag), and a killed run must leave nothing that a later run
# trips over. Usage: message_attacks.sh BIN_DIR
set -u
bin=$(cd "$1" && pwd)
work=$(mktemp -d "${TMPDIR:-/tmp}/navidrive_message_attacks.XXXXXX")
trap 'rm -rf "$work"' EXIT
cd "$work" || exit 1

failures=0 attacks=0
fail() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }

# expect WHAT EXIT_CODE PATTERN [NOT_PATTERN] -- COMMAND...: exit code and stderr (grep -E).
expect() {
  local what=$1 code=$2 pattern=$3 not_pattern=$4
  shift 5
  attacks=$((attacks + 1))
  local rc=0
  "$@" > out.log 2> err.log || rc=$?
  [ "$rc" -eq "$code" ] || fail "$what: exit $rc, expected $code: $(tail -n 2 err.log)"
  grep -Eq -- "$pattern" err.log || fail "$what: stderr lacks /$pattern/: $(tail -n 2 err.log)"
  if [ -n "$not_pattern" ] && grep -Eq -- "$not_pattern" err.log; then fail "$what: stderr has /$not_pattern/"; fi
}

"$bin/nusc-synth" -q --out root --scenes 1 --images 0 --seed 5 || exit 1
"$bin/nusc-slice" -q --dataroot root --version v1.0-mini --out clips.arrow || exit 1

# A missing input: the tool's own error naming the file (exit 1), not CLI11's bare one (exit 2).
expect "action-fit missing --clips" 1 '^\[action-fit\] error: .*nope\.arrow' '' -- \
  "$bin/action-fit" --clips nope.arrow --out a.arrow
expect "action-fit integrate missing --actions" 1 '^\[action-fit\] error: .*nope\.arrow' '' -- \
  "$bin/action-fit" integrate --actions nope.arrow --clips clips.arrow --out p.arrow
expect "navi-gen missing --clips" 1 '^\[navi-gen\] error: .*nope\.arrow' '' -- \
  "$bin/navi-gen" --clips nope.arrow --out r.arrow
expect "navi-gen missing --commands" 1 '^\[navi-gen\] error: .*nope\.arrow' '' -- \
  "$bin/navi-gen" --clips clips.arrow --commands nope.arrow --out r.arrow
expect "shard cat missing file" 1 '^\[shard\] error: .*nope\.arrow' '' -- "$bin/shard" cat nope.arrow
expect "shard head missing file" 1 '^\[shard\] error: .*nope\.arrow' '' -- "$bin/shard" head nope.arrow

# navi-stage: a child's 127, signal and plain code become exit 1 with the cause spelled out.
echo x > in.txt
expect "navi-stage child not found" 1 'exited with code 127: the command was not found' '' -- \
  "$bin/navi-stage" --manifest m.json --in in.txt --out o.txt -- ./no-such-tool
expect "navi-stage child SIGSEGV" 1 'was killed by signal 11 \(Segmentation fault\)' '' -- \
  "$bin/navi-stage" --manifest m.json --in in.txt --out o.txt -- /bin/sh -c 'kill -SEGV $$'
expect "navi-stage child exit 3" 1 '`/bin/sh` exited with code 3' '' -- \
  "$bin/navi-stage" --manifest m.json --in in.txt --out o.txt -- /bin/sh -c 'exit 3'

# A UTF-8 byte-order mark before a table's JSON.
cp -r root bom
printf '\xef\xbb\xbf' | cat - root/v1.0-mini/scene.json > bom/v1.0-mini/scene.json
expect "nusc-slice BOM in scene.json" 1 'scene\.json: starts with a UTF-8 byte-order mark' 'requested type' -- \
  "$bin/nusc-slice" --dataroot bom --version v1.0-mini --out b.arrow

# Numbers in messages: no 300-digit DBL_MAX; negative tolerances refused.
expect "shard head -n -1" 2 'must be a number >= 0, got -1' '[0-9]{40}' -- "$bin/shard" head -n -1 clips.arrow
expect "shard diff --abs-tol -1" 2 '--abs-tol.*must be a number >= 0' '' -- \
  "$bin/shard" diff --abs-tol -1 clips.arrow clips.arrow
expect "shard diff --rel-tol -1" 2 '--rel-tol.*must be a number >= 0' '' -- \
  "$bin/shard" diff --rel-tol -1 clips.arrow clips.arrow

# An output "under" an existing file.
expect "action-fit --out FILE/x.arrow" 1 "output directory 'clips.arrow' is not a directory" '' -- \
  "$bin/action-fit" --clips clips.arrow --out clips.arrow/x.arrow

# Kill tests. nusc-synth killed mid-write: its temp directory is removed by the next run.
attacks=$((attacks + 1))
"$bin/nusc-synth" -q --out big --scenes 200 --images 1 --seed 1 &
pid=$!
for _ in $(seq 100); do [ -d ".big.tmp-$pid" ] && break; sleep 0.05; done
sleep 0.3
kill -9 "$pid" 2> /dev/null
wait "$pid" 2> /dev/null
[ -d ".big.tmp-$pid" ] || fail "nusc-synth kill test: no temp directory to clean (killed too late?)"
"$bin/nusc-synth" -q --out big --scenes 1 --images 0 --seed 1 || fail "nusc-synth after a kill: failed"
ls -a | grep -q '^\.big\.tmp-' && fail "nusc-synth after a kill: stale temp left: $(ls -a | grep '^\.big\.tmp-')"

# driver-sft train killed after it wrote config.json: predict refuses the directory by its marker.
attacks=$((attacks + 1))
"$bin/command-labeler" -q --clips clips.arrow --out commands.arrow || exit 1
"$bin/driver-sft" train -q --clips clips.arrow --commands commands.arrow --no-reason --preset tiny \
  --epochs 1000 --threads 1 --out model &
pid=$!
for _ in $(seq 600); do [ -f model/config.json ] && break; sleep 0.05; done
kill -9 "$pid" 2> /dev/null
wait "$pid" 2> /dev/null
[ -f model/config.json ] || fail "driver-sft kill test: config.json never appeared"
[ -f model/model.pt ] && fail "driver-sft kill test: model.pt exists (killed too late?)"
rc=0
"$bin/driver-sft" predict --model model --clips clips.arrow --commands commands.arrow --out p.arrow 2> err.log || rc=$?
[ "$rc" -eq 1 ] || fail "driver-sft predict on a killed run's directory: exit $rc"
grep -q "model is an incomplete model directory (model/INCOMPLETE is there" err.log ||
  fail "driver-sft predict on a killed run's directory: $(tail -n 2 err.log)"

echo "message attacks: $attacks tried, $failures failed"
[ "$failures" -eq 0 ]
