#!/bin/sh
# Sampling throughput of driver-sft predict, side by side in one run: a pre-change binary
# (BEFORE, e.g. a checkout of the previous commit built into old/: old/driver-sft), this build's
# --decoder reference (the first decoder's arithmetic) and its default --decoder shared-prefix on
# one thread, and the default (shared-prefix on --threads 0: one decoding lane per core), at --k 6
# and at the --samples 96 recipe of docs/driver.md, on the same model and clips; each configuration REPS
# times, interleaved, so that load from other processes hits all of them alike. Prints one line
# per run (sampled trajectories/s: clips x rows decoded per clip / seconds) and the median ratios
# to the first configuration. The rate counts the whole predict (model load and prompt encoding
# too), so the strides leave enough clips for the decode to dominate: 120 clips at --k 6 and 32 at
# --samples 96 of the 2,399 traj-train hold-out clips.
#   BEFORE=old/driver-sft [REPS=3] bench/driver_sample_bench.sh MODEL_DIR CLIPS COMMANDS [STRIDE_K6] [STRIDE_96]
set -eu
MODEL=$1 CLIPS=$2 COMMANDS=$3 STRIDE6=${4:-20} STRIDE96=${5:-75}
NEW=${NEW:-build/bin/driver-sft}
BEFORE=${BEFORE:-}
REPS=${REPS:-3}
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
echo "load: $(cut -d' ' -f1-3 /proc/loadavg); $(nproc) cores"
run() {  # name rows_per_clip stride binary args...
  r_name=$1 r_rows=$2 r_stride=$3 bin=$4
  shift 4
  json=$("$bin" -q predict "$@" --model "$MODEL" --clips "$CLIPS" --commands "$COMMANDS" --temperature 1 --top-p 1 \
    --stride "$r_stride" --out "$OUT/p.arrow" 2>/dev/null) || { echo "$r_name: $bin failed" >&2; return 1; }
  echo "$json" | python3 -c "
import json, sys
j = json.load(sys.stdin)
print('%-26s %8.1f traj/s  (%d clips x %d rows in %.2f s)' % ('$r_name', j['rows'] * $r_rows / j['seconds'], j['rows'], $r_rows, j['seconds']))"
}
for rep in $(seq "$REPS"); do
  for cfg in "k6 6 $STRIDE6 --k 6" "samples96 96 $STRIDE96 --k 6 --samples 96"; do
    set -- $cfg
    name=$1 rows=$2 stride=$3
    shift 3
    [ -n "$BEFORE" ] && run "$name before" "$rows" "$stride" "$BEFORE" "$@"
    run "$name reference-1" "$rows" "$stride" "$NEW" "$@" --decoder reference --threads 1
    run "$name shared-prefix-1" "$rows" "$stride" "$NEW" "$@" --threads 1
    run "$name default" "$rows" "$stride" "$NEW" "$@"
  done
done | tee "$OUT/runs.txt"
python3 - "$OUT/runs.txt" <<'PY'
import collections, statistics, sys
rates = collections.defaultdict(list)
for line in open(sys.argv[1]):
    f = line.split()
    rates[(f[0], f[1])].append(float(f[2]))
for cfg in ("k6", "samples96"):
    base = rates.get((cfg, "before")) or rates.get((cfg, "reference-1"))
    for impl in ("before", "reference-1", "shared-prefix-1", "default"):
        if (cfg, impl) in rates:
            m = statistics.median(rates[(cfg, impl)])
            print("%-10s %-14s median %8.1f traj/s  ratio %.2f" % (cfg, impl, m, m / statistics.median(base)))
PY
