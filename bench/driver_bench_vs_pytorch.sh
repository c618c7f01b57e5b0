#!/bin/sh
# Training tokens/s of driver-sft's libtorch step next to the same model and batch in Python
# PyTorch (Debian's python3-torch 1.13, /usr/bin/python3). Usage, from the build directory's parent:
#   [THREADS=N] bench/driver_bench_vs_pytorch.sh [BUILD_DIR]      (default build; THREADS: torch
#   intra-op threads on both sides, default 2)
# The first lines are this machine's fp32 matmul peak through the same libtorch (the MFU
# denominator); then, per model, our step and PyTorch's.
set -eu
BUILD=${1:-build}
THREADS=${THREADS:-2}
export NAVIDRIVE_THREADS=$THREADS
echo "load: $(cut -d' ' -f1-3 /proc/loadavg); threads per side: $THREADS"
"$BUILD/bin/driver_bench" --benchmark_filter="BM_MatmulPeak" --benchmark_format=console 2>/dev/null | grep BM_ || true
HERE=$(dirname "$0")
for cfg in "128 4 4" "256 6 8"; do
  set -- $cfg
  "$BUILD/bin/driver_bench" --benchmark_filter="BM_MatmulPeak/2048|BM_TrainStep/$1/$2/$3/" --benchmark_format=console 2>/dev/null | grep BM_ || true
  if /usr/bin/python3 -c "import torch" 2>/dev/null; then
    /usr/bin/python3 "$HERE/driver_bench_pytorch.py" --width "$1" --layers "$2" --heads "$3" --vocab 416 \
      --batch-size 16 --seq-len 298 --target-len 140 --steps 3 --threads $THREADS
  else
    echo "python3-torch not installed: apt-get install -y python3-torch"
  fi
done
