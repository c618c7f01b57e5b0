#!/usr/bin/env bash
# Data-parallel Driver training under Slurm: a 2-task `srun driver-sft train --preset tiny` (the
# ranks from SLURM_PROCID / SLURM_NTASKS, the master from SLURM_JOB_NODELIST) writes the loss
# curve of a 1-process run on the same seed and global batch, within fp32 reduction order
# (1e-5 relative); an sbatch script's own shell (SLURM_NTASKS=2, no step) trains as one process.
# Run through slurm_local.sh run, which provides the cluster (SLURM_CONF).
# Usage: srun_train_test.sh SOURCE_DIR BIN_DIR
set -euo pipefail
bin=$(cd "$2" && pwd)
: "${SLURM_CONF:?run me through tests/cluster/slurm_local.sh run}"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
cd "$work"

"$bin/nusc-synth" --out synth --scenes 2 --seed 0 --preset mini > /dev/null 2>&1
"$bin/nusc-slice" -q --dataroot synth --version v1.0-mini --out clips.arrow
"$bin/command-labeler" -q --clips clips.arrow --out commands.arrow
train=(train --clips "$work/clips.arrow" --commands "$work/commands.arrow" --no-reason
       --val-clips "$work/clips.arrow" --val-commands "$work/commands.arrow" --preset tiny --epochs 2 --threads 1)

"$bin/driver-sft" -q "${train[@]}" --out one > one.json
srun -n 2 --cpus-per-task 1 --kill-on-bad-exit=1 --time 5 -o "$work/srun.%t.log" \
  "$bin/driver-sft" "${train[@]}" --out "$work/two" --dist-timeout 60 || \
  { cat srun.*.log >&2; fail "srun -n 2 driver-sft train failed"; }
grep -q "rank 0 of 2 (srun), rendezvous at $(hostname -s):" srun.0.log || \
  fail "rank 0 did not take its rank and master from Slurm: $(cat srun.0.log)"
[ "$(cut -d, -f1-4,6 one/metrics.csv)" = "$(cut -d, -f1-4,6 two/metrics.csv)" ] || \
  fail "other rows than the 1-process run: $(diff <(cut -d, -f1-4,6 one/metrics.csv) <(cut -d, -f1-4,6 two/metrics.csv) | head -4)"
paste -d, <(cut -d, -f5 one/metrics.csv) <(cut -d, -f5 two/metrics.csv) | awk -F, 'NR > 1 {
    d = $1 - $2; if (d < 0) d = -d; if (d > 1e-5 * $1) { print "FAIL: loss row " NR ": " $1 " vs " $2; bad = 1 }
    if (d > worst) worst = d }
  END { if (bad) exit 1; printf "srun -n 2: %d losses equal the 1-process run within 1e-5 relative (largest difference %.2g)\n", NR - 1, worst }'
cmp -s one/config.json two/config.json || fail "config.json differs from the 1-process run's"

# The batch script itself is not a rank: SLURM_NTASKS=2 there, but it trains alone.
sbatch -W -n 2 -o "$work/batch.log" --wrap "$bin/driver-sft -q ${train[*]} --out $work/batch --max-steps 2" > /dev/null \
  || fail "driver-sft in an sbatch script's shell failed: $(cat batch.log)"
grep -q '"steps": 2' batch.log || fail "the batch script's run did not train alone: $(cat batch.log)"
grep -q world_size batch.log && fail "the batch script's run took itself for a rank: $(cat batch.log)"
echo "sbatch -n 2 script shell: trains as one process"
