#!/bin/sh
# shellcheck disable=SC2086  # flag lists split on purpose (see set -f)
# Sampling throughput of driver-sft predict next to the same decode in Python PyTorch
# (bench/driver_sample_pytorch.py on Debian's python3-torch, /usr/bin/python3;
# scripts/install-bench-deps.sh installs it): the same model directory's weights, the same clips'
# prompts (driver-sft export, encoded with the model's tokenizer), the same output grammar, rows
# per clip and batch of clips, temperature 1 / top-p 1, at --k 6 and at the --samples 96 of docs/driver.md,
# REPS times, ours and PyTorch interleaved so that load from other processes hits both alike.
#   [REPS=3] [THREADS=1] [OURS_FLAGS=...] bench/driver_sample_vs_pytorch.sh MODEL_DIR CLIPS COMMANDS [STRIDE_K6] [STRIDE_96]
# (a model trained with reasoning or on action targets also needs REASONS=... / ACTIONS=... shards).
# First a check that both sides decode the same model: their greedy texts on the STRIDE_96 clips.
# Then one line per run (trajectories/s: clips x rows decoded per clip / seconds; generated tokens
# per row), and per configuration the medians and the median of the reps' ratios ours / PyTorch.
# Ours' seconds are predict's whole run (model load, prompts, shard write and, with --samples, the
# consensus and its rescoring); PyTorch's are its decode loop alone.
# The peer has no step bound (predict --max-step-m): a like-for-like run takes a model without
# decode.max_step_m in its config.json (trained before the bound), else ours' line names its bound.
set -euf  # -f: the flag lists below ($SHARDS, $OURS_FLAGS) are split on spaces, never globbed
MODEL=$1 CLIPS=$2 COMMANDS=$3 STRIDE6=${4:-4} STRIDE96=${5:-30}
BIN=${BIN:-build/bin}
PY=${PY:-/usr/bin/python3}
REPS=${REPS:-3}
THREADS=${THREADS:-1}
OURS_FLAGS=${OURS_FLAGS:-}
PEER=$(dirname "$0")/driver_sample_pytorch.py
"$PY" -c "import torch" 2>/dev/null || { echo "$PY has no torch: run scripts/install-bench-deps.sh" >&2; exit 1; }
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
set -- --clips "$CLIPS" --commands "$COMMANDS"
[ -n "${REASONS:-}" ] && set -- "$@" --reasons "$REASONS"
SHARDS="$*"
# the action targets are export's (the assistant turn); predict writes its own
[ -n "${ACTIONS:-}" ] && set -- "$@" --actions "$ACTIONS"
EXPORT_SHARDS="$*"
# the prompt the model was trained on, as export flags
PROMPT_FLAGS=$("$PY" -c "
import json, sys
p = json.load(open(sys.argv[1]))['prompt']
print('--reason' if p['reason'] else '--no-reason', '--command' if p['command'] else '--no-command', '--target', p['target'])
" "$MODEL/config.json")
"$BIN/driver-sft" -q export $EXPORT_SHARDS $PROMPT_FLAGS --out "$OUT/prompts.jsonl"
echo "load: $(cut -d' ' -f1-3 /proc/loadavg); $(nproc) cores; $THREADS thread(s) per side"

ours() {  # name rows stride predict-args...
  o_name=$1 o_rows=$2 o_stride=$3
  shift 3
  json=$("$BIN/driver-sft" -q predict --model "$MODEL" $SHARDS --temperature 1 --top-p 1 --threads "$THREADS" \
    --stride "$o_stride" --out "$OUT/p.arrow" $OURS_FLAGS "$@" 2>"$OUT/err") || { cat "$OUT/err" >&2; return 1; }
  echo "$json" | "$PY" -c "
import json, sys
j = json.load(sys.stdin)
bound = ', step bound %g m' % j['max_step_m'] if j.get('max_step_m') else ''
print('%-10s %-8s %8.1f traj/s  (%d clips x %d rows in %.2f s, %.1f tokens/row%s)' % ('$o_name', 'ours',
      j['rows'] * $o_rows / j['seconds'], j['rows'], $o_rows, j['seconds'],
      j['generated_tokens_per_s'] * j['seconds'] / (j['rows'] * $o_rows), bound))" | tee -a "$OUT/runs.txt"
}
peer() {  # name rows stride peer-args...
  p_name=$1 p_rows=$2 p_stride=$3
  shift 3
  # The BLAS pool sized like torch's, as predict sizes its own (an unsized OpenBLAS pool waits on a
  # second thread at every small product): the peer at its best.
  json=$(OPENBLAS_NUM_THREADS="$THREADS" "$PY" "$PEER" --model "$MODEL" --prompts "$OUT/prompts.jsonl" --rows "$p_rows" --stride "$p_stride" \
    --threads "$THREADS" "$@" 2>"$OUT/err") || { cat "$OUT/err" >&2; return 1; }
  echo "$json" | "$PY" -c "
import json, sys
j = json.load(sys.stdin)
print('%-10s %-8s %8.1f traj/s  (%d clips x %d rows in %.2f s, %.1f tokens/row; weights %s)' % ('$p_name', 'pytorch',
      j['trajectories_per_s'], j['clips'], j['rows_per_clip'], j['seconds'], j['generated_tokens_per_row'], j['weights']))" |
    tee -a "$OUT/runs.txt"
}

# the same model on both sides: greedy decodes agree (up to the ego inputs' 2-decimal rounding)
ours greedy 1 "$STRIDE96" --k 1 >/dev/null
"$BIN/shard" -q cat "$OUT/p.arrow" >"$OUT/greedy_ours.jsonl"
peer greedy 1 "$STRIDE96" --greedy --texts "$OUT/greedy_peer.txt" >/dev/null
"$PY" -c "
import json, sys
ours = [json.loads(l)['candidate_text'][0] for l in open(sys.argv[1])]
peer = [json.loads(l)[0] for l in open(sys.argv[2])]
print('greedy texts identical: %d of %d clips' % (sum(a == b for a, b in zip(ours, peer)), len(ours)))
" "$OUT/greedy_ours.jsonl" "$OUT/greedy_peer.txt"
: >"$OUT/runs.txt"

for _ in $(seq "$REPS"); do
  ours k6 6 "$STRIDE6" --k 6
  peer k6 6 "$STRIDE6" --greedy-first --logprob
  ours samples96 96 "$STRIDE96" --k 6 --samples 96
  peer samples96 96 "$STRIDE96"
done
"$PY" - "$OUT/runs.txt" <<'PY'
import collections, statistics, sys
rates = collections.defaultdict(list)
for line in open(sys.argv[1]):
    f = line.split()
    rates[(f[0], f[1])].append(float(f[2]))
for cfg in ("k6", "samples96"):
    o, p = rates[(cfg, "ours")], rates[(cfg, "pytorch")]
    paired = statistics.median(a / b for a, b in zip(o, p))  # each rep's pair ran back to back
    print("%-10s median ours %8.1f traj/s  pytorch %8.1f traj/s  median ratio ours / pytorch %.2f (per rep: %s)" % (
        cfg, statistics.median(o), statistics.median(p), paired, " ".join("%.2f" % (a / b) for a, b in zip(o, p))))
PY
echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
