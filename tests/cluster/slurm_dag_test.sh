#!/usr/bin/env bash
# The fixture DAG (pipelines/demo.mk, DRIVER=none) through a real Slurm cluster, EXECUTOR=slurm:
#  1. with SHARDS=4 it writes every file a local SHARDS=4 run writes, byte for byte, manifests
#     included, and nothing else outside OUT/slurm-logs; the parts ran as array tasks;
#  2. a second make submits nothing (counted in the cluster's job completion log);
#  3. a job sbatch refuses fails make with sbatch's own message, and submits nothing;
#  4. a failing array task and a failing single job fail make, naming each failed task's log,
#     which holds the tool's error.
# Run through slurm_local.sh run, which provides the cluster (SLURM_CONF, SLURM_LOCAL_DIR).
# Usage: slurm_dag_test.sh SOURCE_DIR BIN_DIR
set -euo pipefail
src=$(cd "$1" && pwd)
bin=$(cd "$2" && pwd)
: "${SLURM_CONF:?run me through tests/cluster/slurm_local.sh run}"
: "${SLURM_LOCAL_DIR:?run me through tests/cluster/slurm_local.sh run}"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
targets=(all reasons actions)
run() {  # run DIR make-args...: make in DIR, its output in DIR/make.log
  local dir=$1; shift
  mkdir -p "$dir"
  (cd "$dir" && make -s -f "$src/pipelines/demo.mk" BIN="$bin" OUT=out DRIVER=none SHARDS=4 "$@" > make.log 2>&1)
}
must_run() { run "$@" || { cat "$1/make.log" >&2; fail "make $* failed"; }; }
files() { (cd "$1/out" && find . -path ./slurm-logs -prune -o -type f -print | sort); }
# Jobs (each array task one) that ended, from the cluster's job completion log.
jobs_ended() { if [ -f "$SLURM_LOCAL_DIR/jobcomp.log" ]; then wc -l < "$SLURM_LOCAL_DIR/jobcomp.log"; else echo 0; fi; }
# Every job of the cluster has left the queue (a make that failed may leave a merge cancelled).
queue_empty() { [ -z "$(squeue -h -o %i)" ]; }

must_run "$work/local" -j2 "${targets[@]}"
must_run "$work/slurm" EXECUTOR=slurm -j8 "${targets[@]}"
[ "$(files "$work/local")" = "$(files "$work/slurm")" ] || \
  fail "the Slurm run wrote other files: $(diff <(files "$work/local") <(files "$work/slurm") | head -5)"
n=0
for f in $(files "$work/local"); do
  cmp -s "$work/local/out/$f" "$work/slurm/out/$f" || fail "not byte-identical to the local run: $f"
  n=$((n + 1))
done
grep -q "navi-train-3: running (no manifest) as a task of an array job" "$work/slurm/make.log" || \
  fail "the navi-gen parts did not run as an array job: $(cat "$work/slurm/make.log")"
arrays=$(grep -c 'ArrayJobId=[0-9]* ArrayTaskId=[0-9]' "$SLURM_LOCAL_DIR/jobcomp.log" || true)
[ "$arrays" -eq 16 ] || fail "expected 16 array tasks (4 parts x navi-gen, action-fit x train, val), found $arrays"
echo "same outputs: $n files written through Slurm (array tasks: $arrays) equal the local run's byte for byte"

before=$(jobs_ended)
must_run "$work/slurm" EXECUTOR=slurm -j8 "${targets[@]}"
grep -q "running" "$work/slurm/make.log" && fail "a second make reran: $(grep running "$work/slurm/make.log")"
[ "$(jobs_ended)" -eq "$before" ] || fail "a second make submitted $(($(jobs_ended) - before)) job(s)"
echo "incremental: a second make submits nothing ($before jobs before and after)"

if run "$work/slurm" EXECUTOR=slurm SLURM_PARTITION=no-such-partition ACTION_MODE=paper actions; then
  fail "a refused submission did not fail make"
fi
grep -q "sbatch refused the job: sbatch: error: .*invalid partition" -i "$work/slurm/make.log" || \
  fail "sbatch's message is not shown: $(cat "$work/slurm/make.log")"
queue_empty || fail "jobs left in the queue: $(squeue)"
[ "$(jobs_ended)" -eq "$before" ] || fail "a refused submission still ran jobs"
echo "refused: make fails with sbatch's message: $(grep -o -m1 'sbatch: error: .*' "$work/slurm/make.log")"

# Each failing task's message names its log; the log holds the tool's own error.
check_failed_logs() {  # check_failed_logs DIR EXPECTED_COUNT WHAT
  local named
  named=$(grep -o 'failed with exit code [0-9]*; log: [^ ]*' "$1/make.log" | sed 's/.*log: //' | sort -u)
  [ "$(echo "$named" | grep -c .)" -eq "$2" ] || fail "$3: expected $2 failed tasks named, got: $(cat "$1/make.log")"
  for log in $named; do
    [ -f "$1/$log" ] || fail "$3: the named log $log does not exist"
    grep -q -- "--no-such-flag" "$1/$log" || fail "$3: the log $log lacks the tool's error: $(cat "$1/$log")"
  done
}
if run "$work/slurm" EXECUTOR=slurm NAVI_FLAGS=--no-such-flag -j8 reasons; then
  fail "failing array tasks did not fail make"
fi
check_failed_logs "$work/slurm" 8 "array tasks"
queue_empty || fail "jobs left in the queue after the failed array tasks: $(squeue)"
echo "failure: failing array tasks fail make, naming their logs, e.g. $(grep -o -m1 'navi-[a-z]*-[0-9]: Slurm job .*' "$work/slurm/make.log")"
if run "$work/slurm" EXECUTOR=slurm SLICE_FLAGS=--no-such-flag -j2 clips; then
  fail "failing single jobs did not fail make"
fi
check_failed_logs "$work/slurm" 2 "single jobs"
echo "failure: failing single jobs fail make, naming their logs, e.g. $(grep -o -m1 'slice-[a-z]*: Slurm job .*' "$work/slurm/make.log")"
