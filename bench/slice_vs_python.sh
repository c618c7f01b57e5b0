#!/usr/bin/env bash
# nusc-slice vs a plain-Python slicer (bench/slice_python.py: json.load each table, index by
# token, loop — what nuscenes-devkit + the paper's loader do) on the train split of
# `nusc-synth --preset trainval` (850 scenes, real table sizes, no images).
#
# Goal (issue 3): nusc-slice <= 10 s wall and <= 3 GB peak RSS on a 2-core machine; >= 20x faster
# and >= 5x less memory than the Python slicer.
#
# Usage: bench/slice_vs_python.sh [BIN_DIR]     (default build/bin)
# Env:   DATAROOT=/tmp/synth-trainval  SYNTH=1 (0: reuse an existing DATAROOT)  PYTHON=python3
#        CHECK=1 (first compare both slicers' output on a small dataroot)
#        PYTHON_TIME_LOG=FILE (reuse the `/usr/bin/time -v` log of an earlier Python run on the same
#        DATAROOT — it takes ~5 min and ~7.5 GB — instead of running it again)
#        RUNS=1 (nusc-slice runs; the fastest is reported, as the machine may be shared)
#
# Last measured (commit 31b6422; 34 k samples, 2.61 M sample_data, 1.196 M annotations; other
# jobs shared the 2 cores): nusc-slice 6.4-9.6 s wall, 5.4-8.5 s CPU, 1.25 GB peak RSS at load ~4.4;
# Python 267 s wall, 143 s CPU, 7.47 GB at load 7.4-8. The loads differed, so compare CPU seconds
# too: 17-27x less CPU; 6.0x less memory.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${1:-build/bin}
DATAROOT=${DATAROOT:-/tmp/synth-trainval}
SYNTH=${SYNTH:-1}
PYTHON=${PYTHON:-python3}
CHECK=${CHECK:-1}
PYTHON_TIME_LOG=${PYTHON_TIME_LOG:-}
RUNS=${RUNS:-1}
OUT_CLIPS=/tmp/trainval_clips.arrow
OUT_PY=/tmp/trainval_clips_py.pkl
LOGS=$(mktemp -d /tmp/slice_vs_python.XXXXXX)

for b in nusc-synth nusc-slice shard; do
  [[ -x "$BIN/$b" ]] || { echo "missing $BIN/$b: build it first (ninja nusc-synth nusc-slice shard)" >&2; exit 1; }
done
[[ -x /usr/bin/time ]] || { echo "/usr/bin/time is required (apt-get install time)" >&2; exit 1; }

# Wall seconds and peak RSS (kB) from a `/usr/bin/time -v` log.
wall_s() {
  awk -F': ' '/Elapsed \(wall clock\)/ {n = split($2, p, ":"); s = 0; for (i = 1; i <= n; i++) s = s * 60 + p[i]; print s}' "$1"
}
rss_kb() { awk -F': ' '/Maximum resident set size/ {print $2}' "$1"; }
cpu_s() { awk -F': ' '/User time/ {u = $2} /System time/ {s = $2} END {print u + s}' "$1"; }

if [[ "$CHECK" == 1 ]]; then
  echo "== check: both slicers compute the same clips (24 trainval scenes, 16 of them train)"
  small=$LOGS/synth-small
  "$BIN/nusc-synth" -q --out "$small" --preset trainval --scenes 24 --overwrite
  "$BIN/nusc-slice" -q --dataroot "$small" --version v1.0-trainval --split train --out "$LOGS/small.arrow" 2>/dev/null
  "$BIN/shard" cat --format jsonl "$LOGS/small.arrow" > "$LOGS/small.jsonl" 2>/dev/null
  "$PYTHON" bench/slice_python.py --dataroot "$small" --version v1.0-trainval --split train \
      --out "$LOGS/small_py.pkl" --compare "$LOGS/small.jsonl"
  rm -rf "$small"
fi

if [[ "$SYNTH" == 1 || ! -d "$DATAROOT/v1.0-trainval" ]]; then
  echo "== nusc-synth --preset trainval -> $DATAROOT"
  /usr/bin/time -v "$BIN/nusc-synth" -q --out "$DATAROOT" --preset trainval --overwrite 2> "$LOGS/synth.time"
  echo "synth: $(wall_s "$LOGS/synth.time") s wall, $(( $(rss_kb "$LOGS/synth.time") / 1024 )) MB peak RSS"
fi
echo "dataset: $(du -sh "$DATAROOT" | cut -f1) ($(du -sh "$DATAROOT/v1.0-trainval" | cut -f1) tables, $(du -sh "$DATAROOT/can_bus" | cut -f1) CAN bus)"
sync

for run in $(seq 1 "$RUNS"); do
  echo "== nusc-slice (train split) run $run; load before: $(cut -d' ' -f1-3 /proc/loadavg)"
  /usr/bin/time -v "$BIN/nusc-slice" -q --dataroot "$DATAROOT" --version v1.0-trainval --split train \
      --out "$OUT_CLIPS" 2> "$LOGS/slice.$run.time"
  echo "   $(wall_s "$LOGS/slice.$run.time") s wall, $(cpu_s "$LOGS/slice.$run.time") s CPU"
  if [[ ! -f "$LOGS/slice.time" ]] || (( $(echo "$(wall_s "$LOGS/slice.$run.time") < $(wall_s "$LOGS/slice.time")" | bc -l) )); then
    cp "$LOGS/slice.$run.time" "$LOGS/slice.time"
  fi
done
if [[ -n "$PYTHON_TIME_LOG" ]]; then
  echo "== python3 bench/slice_python.py (train split): reusing $PYTHON_TIME_LOG"
  cp "$PYTHON_TIME_LOG" "$LOGS/python.time"
else
  echo "== python3 bench/slice_python.py (train split); load before: $(cut -d' ' -f1-3 /proc/loadavg)"
  /usr/bin/time -v "$PYTHON" bench/slice_python.py --dataroot "$DATAROOT" --version v1.0-trainval --split train \
      --out "$OUT_PY" 2> "$LOGS/python.time"
fi
grep '^slice_python:' "$LOGS/python.time" || true

cw=$(wall_s "$LOGS/slice.time"); cr=$(rss_kb "$LOGS/slice.time"); cc=$(cpu_s "$LOGS/slice.time")
pw=$(wall_s "$LOGS/python.time"); pr=$(rss_kb "$LOGS/python.time"); pc=$(cpu_s "$LOGS/python.time")
echo
printf '%-22s %10s %10s %12s\n' "" "wall s" "cpu s" "peak RSS MB"
printf '%-22s %10.2f %10.2f %12.0f\n' "nusc-slice" "$cw" "$cc" "$(echo "$cr / 1024" | bc -l)"
printf '%-22s %10.2f %10.2f %12.0f\n' "python slicer" "$pw" "$pc" "$(echo "$pr / 1024" | bc -l)"
printf 'ratios: %.1fx faster (wall), %.1fx less CPU, %.1fx less memory\n' \
    "$(echo "$pw / $cw" | bc -l)" "$(echo "$pc / $cc" | bc -l)" "$(echo "$pr / $cr" | bc -l)"
awk -v w="$cw" -v r="$cr" 'BEGIN {
  printf "goal <= 10 s wall: %s; goal <= 3 GB peak RSS: %s\n", (w <= 10 ? "met" : "MISSED"), (r <= 3 * 1024 * 1024 ? "met" : "MISSED") }'
awk -v pw="$pw" -v cw="$cw" -v pr="$pr" -v cr="$cr" 'BEGIN {
  printf "goal >= 20x faster: %s; goal >= 5x less memory: %s\n", (pw / cw >= 20 ? "met" : "MISSED"), (pr / cr >= 5 ? "met" : "MISSED") }'
echo "(load on this machine: $(cut -d' ' -f1-3 /proc/loadavg); logs in $LOGS)"
