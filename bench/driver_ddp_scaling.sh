#!/usr/bin/env bash
# Data-parallel training throughput on this machine: driver-sft train at world size 1 and 2
# (1 torch thread per rank, so 2 ranks use 2 cores), on the fixture's 10 synthetic scenes, text
# prompts without reasoning. Prints, per preset, the tokens/s of each world size side by side
# with the time per optimizer step and the part of it spent summing the gradients (all-reduce
# over Gloo on 127.0.0.1).
# Usage: bench/driver_ddp_scaling.sh BIN_DIR [STEPS (default 6)] [PRESETS (default "tiny small")]
set -euo pipefail
bin=$(cd "$1" && pwd)
steps=${2:-6}
presets=${3:-tiny small}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
field() { grep -o "\"$1\": [0-9.]*" "$2" | head -1 | awk '{print $2}'; }

"$bin/nusc-synth" --out synth --scenes 10 --seed 0 --preset mini > /dev/null 2>&1
"$bin/nusc-slice" -q --dataroot synth --version v1.0-mini --out clips.arrow
"$bin/command-labeler" -q --clips clips.arrow --out commands.arrow

printf "%-6s %5s %12s %10s %16s %10s\n" preset world "tokens/s" "s/step" "all-reduce s/step" speedup
for preset in $presets; do
  train=(-q train --clips clips.arrow --commands commands.arrow --no-reason --preset "$preset" --threads 1
         --grad-accum 16 --max-steps "$steps")
  "$bin/driver-sft" "${train[@]}" --out "one-$preset" > "one-$preset.json"
  port=$(free_port)
  RANK=1 WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=$port "$bin/driver-sft" "${train[@]}" --out "two-$preset" \
    > /dev/null &
  RANK=0 WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=$port "$bin/driver-sft" "${train[@]}" --out "two-$preset" \
    > "two-$preset.json"
  wait
  t1=$(field tokens_per_s "one-$preset.json") s1=$(field seconds "one-$preset.json")
  t2=$(field tokens_per_s "two-$preset.json") s2=$(field seconds "two-$preset.json")
  ar=$(field allreduce_seconds "two-$preset.json")
  printf "%-6s %5d %12.0f %10.3f %16s %10s\n" "$preset" 1 "$t1" "$(echo "$s1 / $steps" | bc -l)" "-" "1.00"
  printf "%-6s %5d %12.0f %10.3f %16.4f %10.2f\n" "$preset" 2 "$t2" "$(echo "$s2 / $steps" | bc -l)" \
    "$(echo "$ar / $steps" | bc -l)" "$(echo "$t2 / $t1" | bc -l)"
done
