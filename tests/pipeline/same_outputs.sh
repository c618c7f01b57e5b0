#!/usr/bin/env bash
# Same outputs, byte for byte: runs the fixture DAG (pipelines/demo.mk, tiny Driver, the settings
# below) and the shared-data recipes (released records, scene-0916 with images, 12 traj-train
# scenes with the ego-MLP) with one build, and compares every file they write, across two builds or against the
# hashes recorded from an earlier one. What a change of code structure must not change.
#
#   same_outputs.sh --record FILE  SOURCE_DIR BIN        # write FILE: sha256 of every output
#   same_outputs.sh --golden FILE  SOURCE_DIR BIN        # compare with FILE (what CI runs)
#   same_outputs.sh --before BIN_A SOURCE_DIR BIN        # run both builds, compare file by file
#
# Compared: every shard, metrics.json, report.json, report.md, per_clip.arrow, figure, .glb,
# config.json, tokenizer.json, model.pt and metrics.csv without its wall-clock columns.
# Not compared, and why: *.manifest.json (they hold the tool binaries' own hashes, which differ
# between builds by design); events.out.tfevents.* (wall time in every event); checkpoints/*.pt
# (libtorch keys the optimizer state by tensor address, so two runs of one binary differ; the
# weights are model.pt's); index.html (the page may gain tables, the figures it shows are
# compared); make/tool logs.
# Outputs of torch (the Driver's model, predictions and the reports that score them) depend on the
# floating-point kernels libtorch and OpenBLAS pick for the CPU, so --golden compares them only
# when the recording machine had the same vector extensions (its FLOAT_CPU line) and says so when
# it skips them; every other output is compared everywhere.
# The shared-data part runs only when ../shared/data is present next to the checkout; when it is
# absent it says so, and the golden file's shared entries are then left out of the comparison.
set -euo pipefail

mode=""; ref=""
case "${1:-}" in
  --record|--golden|--before) mode=${1#--}; ref=$2; shift 2 ;;
  *) echo "usage: $0 --record FILE|--golden FILE|--before BIN_A SOURCE_DIR BIN" >&2; exit 2 ;;
esac
[ $# -eq 2 ] || { echo "usage: $0 --$mode $ref SOURCE_DIR BIN" >&2; exit 2; }
src=$(cd "$1" && pwd)
bin=$(cd "$2" && pwd)
shared="$src/../shared/data"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# The fixture DAG as the hashes were recorded: 10 scenes, the mini splits, the tiny Driver's preset
# defaults and no reference model (demo.mk's main-job recipe since is larger; these settings keep
# the comparison about code structure and cheap).
demo_settings=(SYNTH_FLAGS="--scenes 10 --seed 0 --preset mini" TRAIN_SCENES= VAL_SCENES= DRIVER_FLAGS=
               PREDICT_FLAGS= REFERENCE=)

# produce BIN DIR: every output of the recipes below, written by the tools in BIN under DIR.
produce() {
  local b=$1 d=$2
  mkdir -p "$d"
  (cd "$d" && make -s -f "$src/pipelines/demo.mk" BIN="$b" OUT=demo DRIVER=tiny "${demo_settings[@]}" \
      all reasons actions > make.log 2>&1) || { tail -30 "$d/make.log" >&2; fail "demo.mk with $b"; }
  [ -d "$shared" ] || return 0
  (produce_shared "$b" "$d/shared" > "$d/shared.log" 2>&1) || { tail -30 "$d/shared.log" >&2; fail "shared-data recipes with $b"; }
}

# The shared-data recipes, run inside DIR with relative paths only (reports record their inputs'
# paths): DIR/data links to ../shared/data.
produce_shared() {
  local b=$1 recs=data/navidrive-reasons root=data/nuscenes-scene-0916
  mkdir -p "$2" && cd "$2" && mkdir -p rel s0916 traj && ln -sfn "$shared" data
  # released records -> the four shards; the Navigator's reasoning replayed; baselines scored
  "$b/nusc-slice" -q import-navidrive $recs/nuscenes_reasons_mini_val_Qwen_8B.jsonl --out rel
  "$b/command-labeler" -q --clips rel/clips.arrow --out rel/labels.arrow
  "$b/action-fit" -q --clips rel/clips.arrow --mode paper --out rel/actions_paper.arrow
  "$b/navi-gen" -q --clips rel/clips.arrow --backend replay \
    --replay $recs/nuscenes_reasons_mini_val_Qwen_8B.jsonl --out rel/replayed.arrow
  "$b/eval-l2" -q --clips rel/clips.arrow --commands rel/commands.arrow --no-figures --out rel/report
  # scene-0916: real tables, no CAN bus, agents and CAM_FRONT images
  "$b/nusc-slice" -q --dataroot $root --version v1.0-mini --scenes scene-0916 --out s0916/clips.arrow
  "$b/nusc-slice" -q --dataroot $root --version v1.0-mini --scenes scene-0916 \
    --navidrive-jsonl s0916/records.jsonl --out s0916/clips_again.arrow
  "$b/command-labeler" -q --clips s0916/clips.arrow --out s0916/commands.arrow
  "$b/action-fit" -q --clips s0916/clips.arrow --out s0916/actions.arrow
  "$b/navi-gen" -q --clips s0916/clips.arrow --commands s0916/commands.arrow --dataroot $root \
    --backend grounded --out s0916/reasons.arrow
  "$b/eval-l2" -q --clips s0916/clips.arrow --commands s0916/commands.arrow --reasons s0916/reasons.arrow \
    --dataroot $root --out s0916/report
  # 12 real train scenes (ego poses only): the traj-train recipe's stages, with the ego-MLP for speed
  local scenes=scene-0001,scene-0002,scene-0004,scene-0005,scene-0006,scene-0007,scene-0008,scene-0009,scene-0010,scene-0011,scene-0019,scene-0020
  "$b/nusc-slice" -q --dataroot data/nuscenes-traj-train --version v1.0-trainval --scenes $scenes \
    --drop-heading-jumps --out traj/clips.arrow
  "$b/command-labeler" -q --clips traj/clips.arrow --out traj/commands.arrow
  (cd traj && "$b/driver-sft" -q split clips.arrow commands.arrow --val-scenes 3 --seed 1 --out-dir split)
  "$b/driver-sft" -q train --clips traj/split/train_clips.arrow --commands traj/split/train_commands.arrow \
    --val-clips traj/split/val_clips.arrow --val-commands traj/split/val_commands.arrow --no-reason \
    --model mlp --epochs 20 --threads 1 --out traj/mlp
  "$b/driver-sft" -q predict --model traj/mlp --clips traj/split/val_clips.arrow \
    --commands traj/split/val_commands.arrow --out traj/mlp_pred.arrow
  "$b/eval-l2" -q --clips traj/split/val_clips.arrow --predictions traj/mlp_pred.arrow \
    --commands traj/split/val_commands.arrow --out traj/report
}

# The compared content of one file: metrics.csv without its wall-clock columns, else the bytes.
content_hash() {
  case "$1" in
    */metrics.csv) python3 - "$1" <<'EOF' | sha256sum | cut -d' ' -f1 ;;
import csv, sys
rows = list(csv.reader(open(sys.argv[1])))
drop = {i for i, h in enumerate(rows[0]) if h in ("tokens_per_s", "seconds", "wall_s", "elapsed_s")}
for r in rows:
    print(",".join(v for i, v in enumerate(r) if i not in drop))
EOF
    *) sha256sum "$1" | cut -d' ' -f1 ;;
  esac
}

# hashes DIR: "sha256  relative/path" for every compared file under DIR, sorted by path.
hashes() {
  (cd "$1" && find . -type f ! -name '*.manifest.json' ! -name 'events.out.tfevents.*' ! -name 'index.html' \
      ! -name '*.log' ! -path '*/checkpoints/*' | sed 's|^\./||' | LC_ALL=C sort | while read -r f; do
    echo "$(content_hash "$f")  $f"
  done)
}

# The CPU's vector extensions, which choose libtorch's and OpenBLAS' kernels.
float_cpu() { grep -m1 '^flags' /proc/cpuinfo | tr ' ' '\n' | grep -E '^(avx|fma|amx|f16c)' | LC_ALL=C sort | tr '\n' ' '; }
torch_outputs='^[0-9a-f]+  (demo/model/|demo/val/predictions\.arrow|demo/report/|shared/traj/(mlp|report)/|shared/traj/mlp_pred\.arrow)'

compare() {  # compare EXPECTED ACTUAL (hash lists)
  local missing extra changed
  missing=$(join -v1 -1 2 -2 2 <(sort -k2 "$1") <(sort -k2 "$2") | cut -d' ' -f1 || true)
  extra=$(join -v2 -1 2 -2 2 <(sort -k2 "$1") <(sort -k2 "$2") | cut -d' ' -f1 || true)
  changed=$(join -1 2 -2 2 <(sort -k2 "$1") <(sort -k2 "$2") | awk '$2 != $3 {print $1}')
  [ -z "$missing" ] || echo "missing outputs: $missing" >&2
  [ -z "$extra" ] || echo "new outputs: $extra" >&2
  [ -z "$changed" ] || echo "changed outputs: $changed" >&2
  [ -z "$missing$extra$changed" ] || fail "outputs differ"
  echo "same outputs: $(wc -l < "$2") files byte-identical"
}

[ -d "$shared" ] || echo "same_outputs: $shared absent: the shared-data recipes are not run, only the fixture DAG" >&2
produce "$bin" "$work/after"
hashes "$work/after" > "$work/after.sha256"
case $mode in
  record)
    { echo "# FLOAT_CPU $(float_cpu)"; cat "$work/after.sha256"; } > "$ref"
    echo "recorded $(wc -l < "$work/after.sha256") output hashes in $ref" ;;
  golden)
    expected="$work/expected.sha256"
    grep -v '^#' "$ref" > "$expected"
    if [ ! -d "$shared" ]; then grep -v '  shared/' "$expected" > "$expected.1"; mv "$expected.1" "$expected"; fi
    if [ "$(sed -n 's/^# FLOAT_CPU //p' "$ref")" != "$(float_cpu)" ]; then
      echo "same_outputs: this CPU's vector extensions differ from the recording machine's: the" \
        "$(grep -cE "$torch_outputs" "$expected") torch outputs are not compared here" >&2
      for f in "$expected" "$work/after.sha256"; do grep -vE "$torch_outputs" "$f" > "$f.1"; mv "$f.1" "$f"; done
    fi
    compare "$expected" "$work/after.sha256" ;;
  before)
    produce "$(cd "$ref" && pwd)" "$work/before"
    hashes "$work/before" > "$work/before.sha256"
    compare "$work/before.sha256" "$work/after.sha256" ;;
esac
