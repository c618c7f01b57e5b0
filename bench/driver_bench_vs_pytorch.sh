#!/bin/sh
# Training tokens/s of driver-sft's step (--step reference, and --step fast with fp32 and with bf16
# products: --precision) next to the same model
# and batch in Python PyTorch (Debian's python3-torch 1.13, /usr/bin/python3). Usage, from the
# build directory's parent:
#   [THREADS=N] bench/driver_bench_vs_pytorch.sh [BUILD_DIR]      (default build; THREADS: torch
#   intra-op threads on both sides, default 1)
# The first lines are this machine's fp32 matmul peak through the same libtorch and oneDNN's bf16
# one (the MFU denominators, at THREADS threads: bf16 for the bf16 step, fp32 for the others);
# then, per model and sequence length, our three steps and PyTorch's, each with its MFU: model FLOPs (6 x non-embedding parameters per token, the
# attention's score and value products over the full sequence, the head at the target positions)
# per second over that peak.
set -eu
BUILD=${1:-build}
THREADS=${THREADS:-1}
export NAVIDRIVE_THREADS=$THREADS OPENBLAS_NUM_THREADS=$THREADS
echo "load: $(cut -d' ' -f1-3 /proc/loadavg); threads per side: $THREADS"
peak=$("$BUILD/bin/driver_bench" --benchmark_filter="BM_MatmulPeak/2048" --benchmark_format=console 2>/dev/null |
  sed -n 's/.*gflops=\([0-9.]*\).*/\1/p')
bf16_peak=$("$BUILD/bin/driver_bench" --benchmark_filter="BM_MatmulPeakBf16/2048" --benchmark_format=console 2>/dev/null |
  sed -n 's/.*gflops=\([0-9.]*\).*/\1/p')
echo "fp32 matmul peak (2048^3 through libtorch): $peak GFLOP/s; bf16 (oneDNN): ${bf16_peak:-none} GFLOP/s"
export NAVIDRIVE_PEAK_GFLOPS=$peak NAVIDRIVE_BF16_PEAK_GFLOPS=${bf16_peak:-1}
HERE=$(dirname "$0")
have_torch=1
/usr/bin/python3 -c "import torch" 2>/dev/null || have_torch=0
for cfg in "128 4 4 298" "128 4 4 600" "256 6 8 298" "256 6 8 600"; do
  set -- $cfg
  "$BUILD/bin/driver_bench" --benchmark_filter="BM_TrainStep/width:$1/layers:$2/heads:$3/seq:$4/" \
    --benchmark_format=console 2>/dev/null | grep BM_ | sed 's/step:0/reference/; s/step:1/fast-fp32/; s/step:2/fast-bf16/' || true
  if [ $have_torch = 1 ]; then
    /usr/bin/python3 "$HERE/driver_bench_pytorch.py" --width "$1" --layers "$2" --heads "$3" --vocab 416 \
      --batch-size 16 --seq-len "$4" --target-len $(($4 * 140 / 298)) --steps 3 --threads "$THREADS" --peak-gflops "$peak"
  else
    echo "python3-torch not installed: scripts/install-bench-deps.sh"
  fi
done
