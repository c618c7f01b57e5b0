#!/usr/bin/env bash
# Where Slurm cannot start, slurm_local.sh says why and exits 77 (ctest's skip), never 0:
#  1. without the Slurm and munge binaries on PATH;
#  2. as a user other than root (when run as root: as nobody).
# Usage: skip_test.sh
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d)
chmod 755 "$work"
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# A PATH with what the script needs to get as far as its check, and no Slurm.
mkdir "$work/bin"
for t in bash mktemp rm id; do ln -s "$(command -v "$t")" "$work/bin/$t"; done
rc=0
env PATH="$work/bin" bash "$here/slurm_local.sh" run true 2> "$work/err" || rc=$?
[ $rc -eq 77 ] || fail "without Slurm: exit $rc, not 77 (skip): $(cat "$work/err")"
grep -q "not installed: munged slurmctld slurmd sbatch" "$work/err" || fail "without Slurm, the reason is missing: $(cat "$work/err")"
echo "without Slurm: skips saying: $(cat "$work/err")"

rc=0
if [ "$(id -u)" -eq 0 ]; then
  command -v setpriv >/dev/null || { echo "setpriv (util-linux) missing: the non-root case is not checked"; exit 0; }
  # A copy in the world-readable temp dir: the checkout itself may sit in a directory only root can
  # enter (a mktemp -d clone), and what is tested is the script's own refusal, not that.
  cp "$here/slurm_local.sh" "$work/slurm_local.sh" && chmod 755 "$work/slurm_local.sh"
  setpriv --reuid=65534 --regid=65534 --clear-groups env HOME=/ bash "$work/slurm_local.sh" run true 2> "$work/err" || rc=$?
else
  bash "$here/slurm_local.sh" run true 2> "$work/err" || rc=$?
fi
if ! command -v slurmd >/dev/null; then
  echo "Slurm is not installed: the non-root case skipped for that reason (exit $rc)"
  exit 0
fi
[ $rc -eq 77 ] || fail "not root: exit $rc, not 77 (skip): $(cat "$work/err")"
grep -q "slurmd must run as root" "$work/err" || fail "not root, the reason is missing: $(cat "$work/err")"
echo "not root: skips saying: $(cat "$work/err")"
