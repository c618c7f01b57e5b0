#!/usr/bin/env bash
# Wall time of the fixture's per-sample stages (navi-gen grounded and action-fit, train and val
# splits, merges included) with SHARDS=1 and SHARDS=2, through a private single-node Slurm
# cluster (tests/cluster/slurm_local.sh; CPUs = SLURM_LOCAL_CPUS, default 2) and, for reference,
# locally with make -j2. The upstream stages (nusc-synth, slice, label) are built once, locally,
# and not timed; each timed run starts from no reasons/actions shards and no parts.
#
#   bench/slurm_scaling.sh SOURCE_DIR BIN [REPEATS]     # median of REPEATS runs (default 3)
#   SYNTH_FLAGS='--scenes 40 --seed 0 --preset mini' bench/slurm_scaling.sh . build/bin  # a bigger fixture
set -euo pipefail

if [ -z "${SLURM_LOCAL_DIR:-}" ]; then
  here=$(cd "$(dirname "$0")" && pwd)
  exec "$here/../tests/cluster/slurm_local.sh" run "$0" "$@"
fi
[ $# -ge 2 ] || { echo "usage: $0 SOURCE_DIR BIN [REPEATS]" >&2; exit 2; }
src=$(cd "$1" && pwd)
bin=$(cd "$2" && pwd)
repeats=${3:-3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"

demo() { make -s -f "$src/pipelines/demo.mk" BIN="$bin" OUT=out DRIVER=none ${SYNTH_FLAGS:+SYNTH_FLAGS="$SYNTH_FLAGS"} "$@"; }
demo -j2 commands > upstream.log 2>&1 || { cat upstream.log >&2; exit 1; }
clips=$("$bin/shard" stats out/train/clips.arrow 2>/dev/null | grep -o -m1 '[0-9]* rows' || echo "? rows")
clips_val=$("$bin/shard" stats out/val/clips.arrow 2>/dev/null | grep -o -m1 '[0-9]* rows' || echo "? rows")

# Seconds (wall) of one run of the per-sample stages.
timed() {  # timed EXECUTOR SHARDS JOBS
  rm -rf out/*/reasons.arrow* out/*/actions.arrow* out/*/parts out/slurm-logs
  local t0 t1
  t0=$(date +%s.%N)
  demo EXECUTOR="$1" SHARDS="$2" -j"$3" reasons actions > run.log 2>&1 || { cat run.log >&2; exit 1; }
  t1=$(date +%s.%N)
  awk -v a="$t0" -v b="$t1" 'BEGIN {printf "%.2f", b - a}'
}
median() { tr ' ' '\n' | grep . | sort -g | awk '{v[NR] = $1} END {print (NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2)}'; }

declare -A wall
for executor in slurm local; do
  for shards in 1 2; do
    jobs=$([ "$executor" = slurm ] && echo 8 || echo 2)
    runs=""
    for _ in $(seq 1 "$repeats"); do runs+=" $(timed "$executor" "$shards" "$jobs")"; done
    wall[$executor.$shards]=$(echo "$runs" | median)
    echo "$executor SHARDS=$shards:$runs s" >&2
  done
done

# What one job costs here before it does anything: submit `true`, poll squeue every 0.1 s.
empty_job() {
  local t0 id
  t0=$EPOCHREALTIME
  id=$(sbatch --parsable --output=/dev/null --wrap true)
  while [ -n "$(squeue -h -j "$id" -o %i 2>/dev/null)" ]; do sleep 0.1; done
  awk -v a="$t0" -v b="$EPOCHREALTIME" 'BEGIN {printf "%.2f", b - a}'
}
empty=$(for _ in $(seq 1 "$repeats"); do echo "$(empty_job)"; done | tr '\n' ' ' | median)

echo "per-sample stages (navi-gen grounded + action-fit, train $clips + val $clips_val, merges included)"
echo "wall time in s, median of $repeats; node: $(sinfo -h -o %c) CPUs; machine: $(nproc) cores, load $(cut -d' ' -f1 /proc/loadavg)"
printf '%-28s %9s %9s %18s\n' executor SHARDS=1 SHARDS=2 "speed-up (1 / 2)"
for executor in slurm local; do
  a=${wall[$executor.1]} b=${wall[$executor.2]}
  label=$([ "$executor" = slurm ] && echo "slurm (array job + merge)" || echo "local (make -j2)")
  printf '%-28s %9.2f %9.2f %18s\n' "$label" "$a" "$b" "$(awk -v a="$a" -v b="$b" 'BEGIN {printf "%.2fx", a / b}')"
done
echo "an empty Slurm job (sbatch --wrap true until it leaves squeue): $empty s"
