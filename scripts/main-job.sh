#!/usr/bin/env bash
# The main job on the embedded default: the whole DAG (pipelines/demo.mk) on the bundled fixture
# — a synthetic nuScenes dataroot that nusc-synth writes (40 scenes, the first 10 with v1.0-mini
# names, cameras, CAN bus) — with the grounded Navigator, the tiny Driver and the ego-MLP beside
# it, ending with a short summary: the L2 table (at-time and averaged, min-of-6 and single), the
# wall time of each stage and where the full report is.
# Extra arguments go to make, e.g. `./scripts/main-job.sh DRIVER=mlp -j2`.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${BUILD_DIR:-build}/bin
out=${OUT:-out/demo}
driver=tiny
[ -x "$bin/driver-sft" ] || driver=none  # a build that leaves the Driver out (NAVIDRIVE_SKIP)
mkdir -p "$out"
log="$out/main-job.log"
start=$(date +%s.%N)
# navi-stage's progress lines go to the terminal and to the log the stage times are read from; the
# tools' machine-readable summaries (stdout) only to the log.
make -f pipelines/demo.mk BIN="$bin" OUT="$out" DRIVER="$driver" "$@" report > "$out/main-job.stdout.log" 2> >(tee "$log" >&2)
wait
total=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { print b - a }')

# The summary: the report stage's own eval-l2 command (from its manifest, so it is the same
# scoring whether or not the stage just ran) with --summary, into a scratch directory.
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
mapfile -t eval_cmd < <(python3 -c '
import json, sys
cmd = json.load(open(sys.argv[1]))["command"]
i = cmd.index("--out")
print("\n".join(cmd[:i] + cmd[i + 2:]))' "$out/report.manifest.json")
echo
"${eval_cmd[@]}" --summary --no-figures --out "$scratch/report" | grep -v '^Report: '
if [ -f "$out/model/config.json" ]; then
  python3 -c '
import json, sys
p = json.load(open(sys.argv[1])).get("prompt", {})
parts = ["ego state", "past trajectory"] + (["command"] if p.get("command") else []) + (["front image"] if p.get("image") else [])
print("Driver prompt: " + ", ".join(parts) + ". Navigator reasoning in the prompt: " +
      ("yes" if p.get("reason") else "no (--no-reason)") + ".")' "$out/model/config.json"
fi
echo
echo "Stage wall time (s; stages that were up to date are not listed):"
sed -n 's/^.*\] info: \([^:]*\): done in \([0-9.]*\) s$/  \1 \2/p' "$log" | awk '{printf "  %-22s %7.1f\n", $1, $2}'
printf '  %-22s %7.1f\n' "whole job" "$total"
echo
echo "Full report: $out/report/report.md; figures and tables: $out/report/index.html"
