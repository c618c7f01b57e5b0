#!/usr/bin/env bash
# driver-sft train as two local processes over c10d/Gloo (torchrun's variables, 127.0.0.1, a free
# port), against one process on the same seed and global batch:
#  1. the loss curve (train and validation rows of metrics.csv) equals the 1-process run's
#     within fp32 reduction order (1e-5 relative), the other columns exactly;
#  2. rank 1 writes nothing (its --out stays absent); rank 0's directory is complete;
#  3. --resume at world size 2 from a 1-process run's epoch-1 checkpoint continues its curve;
#  4. a rank killed mid-run makes the other fail within --dist-timeout, saying so; a rank that
#     never comes fails the rendezvous within it;
#  5. bad launches fail naming the variable: WORLD_SIZE without MASTER_ADDR, RANK >= WORLD_SIZE,
#     a port in use, other flags on one rank.
# Usage: distributed_train_test.sh BIN_DIR
set -euo pipefail
bin=$(cd "$1" && pwd)
work=$(mktemp -d)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; rm -rf "$work"; }
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
cd "$work"

"$bin/nusc-synth" --out synth --scenes 2 --seed 0 --preset mini > /dev/null 2>&1
"$bin/nusc-slice" -q --dataroot synth --version v1.0-mini --out clips.arrow
"$bin/command-labeler" -q --clips clips.arrow --out commands.arrow
train=(-q train --clips clips.arrow --commands commands.arrow --no-reason --val-clips clips.arrow
       --val-commands commands.arrow --preset tiny --threads 1)
# rank R of 2 on PORT: rank.R.log holds its stderr and stdout
launch() {  # launch R PORT OUT [flags...]
  local r=$1 port=$2 out=$3; shift 3
  RANK=$r WORLD_SIZE=2 LOCAL_RANK=$r MASTER_ADDR=127.0.0.1 MASTER_PORT=$port \
    "$bin/driver-sft" "${train[@]}" --out "$out" "$@" > "rank.$r.log" 2>&1
}
# the same in the background, the process itself in $rank_pid (and killed on exit)
start() {  # start R PORT OUT [flags...]
  local r=$1 port=$2 out=$3; shift 3
  RANK=$r WORLD_SIZE=2 LOCAL_RANK=$r MASTER_ADDR=127.0.0.1 MASTER_PORT=$port \
    "$bin/driver-sft" "${train[@]}" --out "$out" "$@" > "rank.$r.log" 2>&1 &
  rank_pid=$!
  pids+=("$rank_pid")
}
# Same steps, columns but the loss equal; losses within 1e-5 relative; the timing column aside.
same_curve() {  # same_curve A.csv B.csv
  [ "$(cut -d, -f1-4,6 "$1")" = "$(cut -d, -f1-4,6 "$2")" ] || \
    fail "$2: other rows than $1: $(diff <(cut -d, -f1-4,6 "$1") <(cut -d, -f1-4,6 "$2") | head -4)"
  paste -d, <(cut -d, -f5 "$1") <(cut -d, -f5 "$2") | awk -F, -v a="$1" 'NR > 1 {
      d = $1 - $2; if (d < 0) d = -d; if (d > 1e-5 * $1) { print "loss " NR ": " $1 " vs " $2; bad = 1 }
      if (d > worst) worst = d }
    END { if (bad) exit 1; printf "%d losses within 1e-5 relative (largest difference %.2g)\n", NR - 1, worst }'
}

"$bin/driver-sft" "${train[@]}" --epochs 2 --out one > one.json
port=$(free_port)
start 1 "$port" rank1-out --epochs 2
launch 0 "$port" two --epochs 2 || { cat rank.0.log rank.1.log >&2; fail "rank 0 failed"; }
wait "$rank_pid" || { cat rank.1.log >&2; fail "rank 1 failed"; }
same_curve one/metrics.csv two/metrics.csv || fail "world size 2's loss curve is not world size 1's"
grep -q '"world_size": 2' rank.0.log || fail "rank 0 did not report the world size: $(cat rank.0.log)"
[ ! -e rank1-out ] || fail "rank 1 wrote into its --out: $(find rank1-out)"
[ ! -s rank.1.log ] || fail "rank 1 printed: $(cat rank.1.log)"
for f in config.json tokenizer.json model.pt checkpoints/epoch-1.pt metrics.csv; do
  [ -s "two/$f" ] || fail "rank 0 did not write $f"
done
cmp -s one/config.json two/config.json || fail "config.json differs from the 1-process run's"
echo "world size 2 == world size 1: $(same_curve one/metrics.csv two/metrics.csv)"

# --resume at another world size: the 1-process run's epoch 1, then epoch 2 on two ranks
mkdir resumed && cp -r one/config.json one/tokenizer.json one/metrics.csv one/checkpoints resumed/
rm resumed/checkpoints/epoch-2.pt
port=$(free_port)
start 1 "$port" resumed --epochs 2 --resume
launch 0 "$port" resumed --epochs 2 --resume || { cat rank.0.log rank.1.log >&2; fail "the resumed rank 0 failed"; }
wait "$rank_pid" || { cat rank.1.log >&2; fail "the resumed rank 1 failed"; }
same_curve one/metrics.csv resumed/metrics.csv || fail "--resume at world size 2 left the 1-process curve"
echo "--resume at world size 2 of a 1-process run: $(same_curve one/metrics.csv resumed/metrics.csv)"

# A rank dies: the other fails within --dist-timeout (10 s), saying what happened.
port=$(free_port)
start 1 "$port" dead --epochs 1000
victim=$rank_pid
start 0 "$port" dead --epochs 1000 --dist-timeout 10
survivor=$rank_pid
for _ in $(seq 200); do [ -s dead/metrics.csv ] && break; sleep 0.1; done
[ -s dead/metrics.csv ] || fail "the run to kill a rank of did not start: $(cat rank.0.log rank.1.log)"
kill -9 "$victim"
t0=$(date +%s)
if wait "$survivor"; then fail "rank 0 succeeded after rank 1 was killed"; fi
elapsed=$(($(date +%s) - t0))
[ "$elapsed" -le 15 ] || fail "rank 0 took ${elapsed} s to fail after rank 1 died (bound: 10 s + slack)"
grep -q "rank 0: .* failed: a rank of 2 exited" rank.0.log || fail "rank 0's error does not say why: $(cat rank.0.log)"
echo "a killed rank: the other exits within ${elapsed} s: $(grep -o -m1 'rank 0: .*failed: a rank of 2 exited' rank.0.log)"

# A rank that hangs (stopped): the other fails when Gloo's --dist-timeout (5 s) runs out.
port=$(free_port)
start 1 "$port" hung1 --epochs 1000
stopped=$rank_pid
start 0 "$port" hung --epochs 1000 --dist-timeout 5
survivor=$rank_pid
for _ in $(seq 200); do [ -s hung/metrics.csv ] && break; sleep 0.1; done
kill -STOP "$stopped"
t0=$(date +%s)
if wait "$survivor"; then fail "rank 0 succeeded while rank 1 was stopped"; fi
elapsed=$(($(date +%s) - t0))
kill -9 "$stopped"
[ "$elapsed" -le 10 ] || fail "rank 0 took ${elapsed} s to fail while rank 1 hung (bound: 5 s + slack)"
grep -q "rank 0: .* failed: a rank of 2 exited, or did not get there within --dist-timeout 5 s" rank.0.log || \
  fail "rank 0's error does not say why: $(cat rank.0.log)"
echo "a hung rank: the other exits after ${elapsed} s: $(grep -o -m1 'Timed out.*' rank.0.log)"

# A rank that never comes: rank 0 gives up the rendezvous after --dist-timeout (the store's
# wait for the workers, then the process group's).
t0=$(date +%s)
if launch 0 "$(free_port)" alone --dist-timeout 3; then fail "rank 0 trained without rank 1"; fi
elapsed=$(($(date +%s) - t0))
[ "$elapsed" -le 15 ] || fail "a missing rank took ${elapsed} s to fail (bound: 2 x 3 s + slack)"
grep -q "rank 0: connecting the process group failed: a rank of 2 exited, or did not get there within --dist-timeout 3 s" rank.0.log || fail "no rendezvous error: $(cat rank.0.log)"
echo "a missing rank: rank 0 fails the rendezvous in ${elapsed} s"

# Bad launches: exit 2 and the variable named.
bad() {  # bad PATTERN ENV... : driver-sft under ENV fails with status 2, PATTERN in its message
  local pattern=$1; shift
  set +e; env "$@" "$bin/driver-sft" "${train[@]}" --out bad > bad.log 2>&1; local rc=$?; set -e
  [ "$rc" -eq 2 ] || fail "$* exited $rc, not 2: $(cat bad.log)"
  grep -q -- "$pattern" bad.log || fail "$*: no '$pattern' in: $(cat bad.log)"
  echo "bad launch ($*): $(grep -o -m1 -- "$pattern.*" bad.log | cut -c1-100)"
}
bad "MASTER_ADDR is not set" RANK=0 WORLD_SIZE=2
bad "RANK=2 must be in \[0, WORLD_SIZE=2)" RANK=2 WORLD_SIZE=2 MASTER_ADDR=127.0.0.1
bad "WORLD_SIZE='two' is not an integer" RANK=0 WORLD_SIZE=two MASTER_ADDR=127.0.0.1
bad "SLURM_JOB_NODELIST: 'n\[1-2': '\[' without '\]'" SLURM_STEP_ID=0 SLURM_PROCID=0 SLURM_NTASKS=2 SLURM_JOB_NODELIST='n[1-2'
port=$(free_port)
python3 -c 'import socket, sys, time; s = socket.socket(); s.bind(("0.0.0.0", int(sys.argv[1]))); s.listen(); time.sleep(60)' \
  "$port" & pids+=($!)
sleep 0.5
bad "MASTER_PORT=$port: rank 0 cannot listen on it" RANK=0 WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT="$port"

# One rank with other flags: both fail, naming the rank that differs.
port=$(free_port)
start 1 "$port" other --lr 0.002
if launch 0 "$port" other; then fail "rank 0 trained with a rank launched with other flags"; fi
if wait "$rank_pid"; then fail "rank 1 trained with other flags than rank 0"; fi
grep -q "rank 1's training options and examples differs from rank 0's" rank.0.log || \
  fail "rank 0 does not name the rank with other flags: $(cat rank.0.log)"
grep -q "rank 1's training options and examples differs from rank 0's" rank.1.log || \
  fail "rank 1 does not say its flags differ: $(cat rank.1.log)"
echo "other flags on rank 1: $(grep -o -m1 "rank 1's training options.*rank 0's" rank.0.log)"
