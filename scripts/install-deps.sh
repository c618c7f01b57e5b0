#!/usr/bin/env bash
# Installs every build, test and benchmark dependency of navidrive on Debian 12 (run as root).
# Idempotent: packages already present are left as they are.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  libflatbuffers-dev flatbuffers-compiler
  libzstd-dev liblz4-dev
  libcli11-dev libfmt-dev
  libsimdjson-dev nlohmann-json3-dev
  libxxhash-dev libisal-dev libsleef-dev
  libeigen3-dev libsuitesparse-dev
  libopencv-dev libassimp-dev
  libtorch-dev libopenblas0-pthread libgloo-dev
  libsentencepiece-dev
  libcurl4-openssl-dev libcpp-httplib-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3-numpy
  libclang-rt-14-dev
  chromium fonts-dejavu-core
  slurm-wlm munge
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# Node.js 20 with its bundled npm is on the machine image (the interop tests need it); Debian's own
# nodejs 18 and its separate npm package conflict with that install, so take Debian's only if absent.
command -v node >/dev/null 2>&1 || missing+=(nodejs npm)

if [ ${#missing[@]} -gt 0 ]; then
  echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "install-deps: all ${#packages[@]} Debian packages present" >&2
fi
