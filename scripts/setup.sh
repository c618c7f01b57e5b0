#!/usr/bin/env bash
# One command from a fresh Debian 12 machine (as root) to a working navidrive: installs every
# dependency, builds (Release), and runs the main job on the bundled fixture.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
build=${BUILD_DIR:-build}
# The same configuration as scripts/test.sh (warnings are errors in both), so that test.sh after
# this builds nothing again.
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DNAVIDRIVE_WERROR=${NAVIDRIVE_WERROR:-ON} >/dev/null
cmake --build "$build" -j "$(nproc)"
./scripts/main-job.sh
