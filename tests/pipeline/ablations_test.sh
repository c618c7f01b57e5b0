#!/usr/bin/env bash
# pipelines/ablations.mk end to end on a small nusc-synth dataroot (images included, so the image
# variants run too), with a Driver shrunk to a few optimizer steps:
#  1. the DAG completes and writes both tables, one row per variant, switches read from the models
#     (each predict picks its 2 candidates from 4 samples by risk selection, the actions variant
#     in the waypoints its actions drive);
#  2. a second make runs nothing;
#  3. changing one variant's flags reruns exactly that variant's train and predict, the eval
#     report and the table;
#  4. the upstream stages are nuscenes.mk's (slice, label, navi-gen, action-fit), run once;
#  5. with ../shared/data present: the released-records upstream (import-navidrive) on a few
#     records, and its no-op rerun (skipped with a message otherwise).
# Usage: ablations_test.sh SOURCE_DIR BIN_DIR
set -euo pipefail
src=$(cd "$1" && pwd)
bin=$(cd "$2" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$bin/nusc-synth" -q --out "$work/dataroot" --preset mini --scenes 2 --samples-per-scene 24 --agents 2 \
  --image-width 64 --image-height 36 --no-sweeps
scenes=$(sed -n 's/.*"name": *"\(scene-[0-9]*\)".*/\1/p' "$work/dataroot/v1.0-mini/scene.json" | sort)
train_scene=$(echo "$scenes" | sed -n 1p)
val_scene=$(echo "$scenes" | sed -n 2p)
[ -n "$train_scene" ] && [ -n "$val_scene" ] || fail "nusc-synth wrote no two scenes: $scenes"

tiny="--preset tiny --layers 1 --width 32 --heads 2 --context 1024 --epochs 1 --batch-size 4 --grad-accum 1 --max-steps 2"
args=(BIN="$bin" OUT=out DATAROOT="$work/dataroot" TRAIN_SCENES="$train_scene" VAL_SCENES="$val_scene"
      VARIANTS="full no_reason actions full_image" DRIVER_FLAGS="$tiny" K=2 BOOTSTRAP=50
      PREDICT_FLAGS="--samples 4 --temperature 1 --top-p 1"
      FLAGS_mlp="--model mlp --no-reason --epochs 2 --batch-size 8")
run() {  # run DIR make-args...
  local dir=$1; shift
  mkdir -p "$dir"
  (cd "$dir" && make -s -f "$src/pipelines/ablations.mk" "$@" > make.log 2>&1) || { cat "$dir/make.log" >&2; return 1; }
}
ran() { grep -o '[a-z_-]*: running' "$1/make.log" | sed 's/: running//' | sort | tr '\n' ' '; }

a=$work/a
run "$a" "${args[@]}" || fail "first run failed"
t=$a/out/table.md
[ -s "$t" ] || fail "no table.md"
grep -q "Table 3 analog" "$t" && grep -q "Table 2 analog" "$t" || fail "table.md lacks a table: $(cat "$t")"
grep -q "validation set is tiny" "$t" || fail "table.md does not say how small the val set is"
# Table 3 rows: reason | command | image | variant, the switches as the models were trained.
grep -q "^| ✓ | ✓ | – | full |" "$t" || fail "no full row in Table 3: $(cat "$t")"
grep -q "^| – | ✓ | – | no_reason |" "$t" || fail "no no_reason row in Table 3: $(cat "$t")"
grep -q "^| ✓ | ✓ | ✓ | full_image |" "$t" || fail "no full_image row in Table 3: $(cat "$t")"
grep -q "^| actions | reason+command | actions |" "$t" || fail "no actions row in Table 2: $(cat "$t")"
grep -q "^| waypoints | reason+command | full |" "$t" || fail "no waypoints row in Table 2: $(cat "$t")"
grep -q "^| ego-MLP | mlp |" "$t" && grep -q "^| constant velocity | cv |" "$t" || fail "references missing: $(cat "$t")"
grep -q '\[[0-9.]*, [0-9.]*\]' "$t" || fail "no confidence intervals in the table"
first=$(ran "$a")
for s in slice-train slice-val label-train label-val navi-train navi-val actions-train actions-val \
         train-full train-no_reason train-actions train-full_image train-mlp \
         predict-full predict-no_reason predict-actions predict-full_image predict-mlp eval table; do
  case " $first " in *" $s "*) ;; *) fail "stage $s did not run on the first make: $first" ;; esac
done
[ "$(echo "$first" | wc -w)" = 20 ] || fail "the first make ran other stages than the 20 expected: $first"
echo "complete: 20 stages (shared upstream once, 5 models), both tables with CIs"

run "$a" "${args[@]}" || fail "second run failed"
[ -z "$(ran "$a")" ] || fail "a second make reran: $(ran "$a")"
echo "no-op: a second make runs nothing"

run "$a" "${args[@]}" FLAGS_no_reason="--no-reason --command --no-image --target waypoints --seed 7" \
  || fail "run with one variant's flags changed failed"
[ "$(ran "$a")" = "eval predict-no_reason table train-no_reason " ] \
  || fail "changing FLAGS_no_reason reran: '$(ran "$a")'"
echo "incremental: one variant's flags rerun that variant's train and predict, the report and the table"

released=$src/../shared/data/navidrive-reasons
if [ -f "$released/nuscenes_reasons_mini_Qwen_8B.jsonl" ] && [ -f "$released/nuscenes_reasons_mini_val_Qwen_8B.jsonl" ]; then
  head -n 12 "$released/nuscenes_reasons_mini_Qwen_8B.jsonl" > "$work/train.jsonl"
  head -n 6 "$released/nuscenes_reasons_mini_val_Qwen_8B.jsonl" > "$work/val.jsonl"
  rargs=(BIN="$bin" OUT=out TRAIN_JSONL="$work/train.jsonl" VAL_JSONL="$work/val.jsonl" VARIANTS="full ego_only"
         REFERENCES= DRIVER_FLAGS="$tiny" K=2 BOOTSTRAP=50)
  r=$work/r
  run "$r" "${rargs[@]}" || fail "released-records run failed"
  [ "$(ran "$r")" = "eval import-train import-val predict-ego_only predict-full table train-ego_only train-full " ] \
    || fail "released-records run ran '$(ran "$r")'"
  grep -q "^| – | – | – | ego_only |" "$r/out/table.md" || fail "no ego_only row: $(cat "$r/out/table.md")"
  run "$r" "${rargs[@]}" || fail "released-records rerun failed"
  [ -z "$(ran "$r")" ] || fail "released-records second make reran: $(ran "$r")"
  echo "released records: import-navidrive upstream, tables, no-op rerun"
else
  echo "released records: skipped, $released is absent on this machine"
fi
