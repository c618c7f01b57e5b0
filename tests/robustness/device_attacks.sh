#!/usr/bin/env bash
# Device and link attacks: an output that is a character device, a FIFO, /dev/stdout or a symlink
# is written through (the device stays a device, the link stays a link and its target gets the
# bytes); a 254-character output name works; a path over PATH_MAX is refused saying so; a FIFO as
# an input is refused at once instead of blocking.
# Usage: device_attacks.sh BIN_DIR
set -u
bin=$(cd "$1" && pwd)
work=$(mktemp -d "${TMPDIR:-/tmp}/navidrive_device_attacks.XXXXXX")
trap 'rm -rf "$work"' EXIT
cd "$work" || exit 1

failures=0 attacks=0
fail() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }
attack() { attacks=$((attacks + 1)); }
hash_of() { sha256sum "$1" 2>/dev/null | cut -d' ' -f1; }

"$bin/nusc-synth" -q --out root --scenes 2 --images 0 --seed 3 || exit 1
"$bin/nusc-slice" -q --dataroot root --version v1.0-mini --out clips.arrow || exit 1
"$bin/command-labeler" -q --clips clips.arrow --out commands.arrow || exit 1
"$bin/navi-gen" -q --clips clips.arrow --out reasons.arrow || exit 1
"$bin/driver-sft" -q export --clips clips.arrow --commands commands.arrow --reasons reasons.arrow --out export.jsonl \
  || exit 1
want=$(hash_of commands.arrow)

# A character device: a twin of /dev/null (1, 3) made here, so a tool that replaces it harms nothing.
attack
if mknod null c 1 3 2> /dev/null; then
  "$bin/command-labeler" -q --clips clips.arrow --out null || fail "command-labeler --out a device: exit $?"
  [ -c null ] || fail "command-labeler --out a device: the device was replaced by a $(stat -c %F null)"
  ls -a | grep -q '^\.null\.tmp-' && fail "command-labeler --out a device: a temp was left"
else
  echo "device_attacks: mknod refused (not root): the character-device case runs as the FIFO case only" >&2
fi

# A FIFO with a reader: the reader gets the shard's bytes, the FIFO stays.
attack
mkfifo pipe.arrow
timeout 60 cat pipe.arrow > from_pipe.arrow &
reader=$!
"$bin/command-labeler" -q --clips clips.arrow --out pipe.arrow || fail "command-labeler --out a FIFO: exit $?"
wait "$reader"
[ -p pipe.arrow ] || fail "command-labeler --out a FIFO: the FIFO was replaced"
[ "$(hash_of from_pipe.arrow)" = "$want" ] || fail "command-labeler --out a FIFO: the reader got other bytes"

# /dev/stdout: the text and the shard outputs go to the tool's standard output.
attack
"$bin/driver-sft" -q export --clips clips.arrow --commands commands.arrow --reasons reasons.arrow --out /dev/stdout \
  > stdout.jsonl || fail "driver-sft export --out /dev/stdout: exit $?"
[ "$(hash_of stdout.jsonl)" = "$(hash_of export.jsonl)" ] || fail "driver-sft export --out /dev/stdout: other bytes"
attack
"$bin/command-labeler" -q --clips clips.arrow --out /dev/stdout | cat > piped.arrow
[ "$(hash_of piped.arrow)" = "$want" ] || fail "command-labeler --out /dev/stdout into a pipe: other bytes"
attack
"$bin/shard" cat --out /dev/stdout commands.arrow > cat.arrow || fail "shard cat --out /dev/stdout: exit $?"
"$bin/shard" diff commands.arrow cat.arrow > /dev/null 2>&1 || fail "shard cat --out /dev/stdout: not the input's rows"

# A symlink: it stays, its target gets the new bytes (a chain of two, and a relative target).
attack
mkdir -p real && echo stale > real/target.arrow && ln -s real/target.arrow link.arrow && ln -s link.arrow link2.arrow
"$bin/command-labeler" -q --clips clips.arrow --out link2.arrow || fail "command-labeler --out a symlink: exit $?"
[ -L link.arrow ] && [ -L link2.arrow ] || fail "command-labeler --out a symlink: the link was replaced"
[ "$(hash_of real/target.arrow)" = "$want" ] || fail "command-labeler --out a symlink: the target is stale"

# A 254-character name (its temp name must still fit in 255), a path past PATH_MAX.
attack
long=$(printf 'n%.0s' $(seq 248)).arrow
"$bin/command-labeler" -q --clips clips.arrow --out "$long" 2> err.log || fail "a 254-character name: $(tail -n 2 err.log)"
[ "$(hash_of "$long")" = "$want" ] || fail "a 254-character name: not written"
attack
deep=$(printf 'd%.0s' $(seq 200)); deep=$(printf "$deep/%.0s" $(seq 21))
rc=0; "$bin/command-labeler" --clips clips.arrow --out "${deep}x.arrow" 2> err.log || rc=$?
[ "$rc" -eq 2 ] || fail "a path over PATH_MAX: exit $rc, not 2"
grep -q 'PATH_MAX' err.log || fail "a path over PATH_MAX: $(tail -n 2 err.log)"
grep -q 'does not exist' err.log && fail "a path over PATH_MAX reported as a missing directory"
# The same for the directory outputs, whose parents are made first.
for tool in "eval-l2 --clips clips.arrow --baseline cv --no-figures --out ${deep}report" \
            "driver-sft split clips.arrow commands.arrow --val-scenes 1 --out-dir ${deep}split"; do
  attack
  rc=0; "$bin"/$tool 2> err.log || rc=$?
  [ "$rc" -eq 2 ] && grep -q 'PATH_MAX' err.log || fail "${tool%% *} into a path over PATH_MAX: exit $rc: $(tail -c 300 err.log)"
done

# A FIFO as an input, with no writer: refused at once, naming it (timeout: a blocked read is the failure).
mkfifo in.arrow in.jsonl
attack
rc=0; timeout 20 "$bin/command-labeler" --clips in.arrow --out c2.arrow 2> err.log || rc=$?
[ "$rc" -eq 1 ] || fail "command-labeler --clips a FIFO: exit $rc (124: it blocked)"
grep -q 'in.arrow: is a FIFO' err.log || fail "command-labeler --clips a FIFO: $(tail -n 2 err.log)"
attack
rc=0; timeout 20 "$bin/nusc-slice" import-navidrive in.jsonl --out imp 2> err.log || rc=$?
[ "$rc" -eq 1 ] || fail "import-navidrive of a FIFO: exit $rc (124: it blocked)"
grep -q 'in.jsonl: is a FIFO' err.log || fail "import-navidrive of a FIFO: $(tail -n 2 err.log)"

echo "device attacks: $attacks tried, $failures failed"
[ "$failures" -eq 0 ]
