#!/usr/bin/env bash
# Builds navidrive (warnings are errors) and runs the test suite with ctest. The interop tests
# install the pinned apache-arrow npm packages into the build tree (npm registry needed once); the
# fuzz test runs the shard reader under ASan + UBSan on a bounded budget. The build is configured
# exactly as scripts/setup.sh configures it, so after setup this builds nothing again.
#   ./scripts/test.sh               # everything (what CI runs)
#   ./scripts/test.sh --quick       # the unit tier alone (ctest -L unit): a few minutes
#   ./scripts/test.sh -R '^shard\.' # extra arguments go to ctest
#   ./scripts/test.sh -L e2e        # one tier: unit, e2e, cluster or fuzz
set -euo pipefail
cd "$(dirname "$0")/.."
build=${BUILD_DIR:-build}
jobs=${JOBS:-$(nproc)}
tier=()
if [[ "${1:-}" == "--quick" ]]; then
  tier=(-L '^unit$')
  shift
fi
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DNAVIDRIVE_WERROR=${NAVIDRIVE_WERROR:-ON} >/dev/null
cmake --build "$build" -j "$jobs"
ctest --test-dir "$build" --output-on-failure -j "$jobs" "${tier[@]}" "$@"
