#!/usr/bin/env bash
# A private single-node Slurm cluster on localhost, for the cluster.* tests and the Slurm benches:
# its own munge key and munged socket, slurm.conf, state, spool and logs in one directory, its own
# ports, so it touches no system Slurm or munge and several can run side by side.
#
#   slurm_local.sh start DIR     start munged, slurmctld and slurmd with everything under DIR
#   slurm_local.sh env DIR       print the environment a client needs (SLURM_CONF)
#   slurm_local.sh stop DIR      cancel its jobs, stop its daemons (the ones start recorded)
#   slurm_local.sh run CMD...    a fresh cluster in a temp dir, CMD run against it (SLURM_CONF and
#                                SLURM_LOCAL_DIR exported), the cluster stopped afterwards even when
#                                CMD fails or is interrupted; exits with CMD's code
#
# Where the cluster cannot start (Slurm or munge not installed, not root, a daemon that does not
# come up) it says why on stderr and exits 77, which ctest reports as skipped (SKIP_RETURN_CODE).
# SLURM_LOCAL_CPUS (default 2) sets the node's CPU count.
set -euo pipefail

readonly SKIP=77
host=""  # the node's name, `hostname -s`, set by start

skip() { echo "slurm_local: cannot start a local Slurm cluster: $*; skipping" >&2; exit "$SKIP"; }

check_prerequisites() {
  local missing=()
  for b in munged slurmctld slurmd sbatch scontrol squeue scancel sinfo hostname python3; do
    command -v "$b" >/dev/null 2>&1 || missing+=("$b")
  done
  [ ${#missing[@]} -eq 0 ] || skip "not installed: ${missing[*]} (scripts/install-deps.sh installs slurm-wlm and munge)"
  # slurmd starts each job as its submitting user, which takes root.
  [ "$(id -u)" -eq 0 ] || skip "slurmd must run as root (running as $(id -un))"
}

free_port() {
  python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

start_munge() {
  local d=$1
  mkdir -p "$d/munge"
  chmod 700 "$d/munge"
  if command -v mungekey >/dev/null 2>&1; then
    mungekey --create --keyfile="$d/munge/munge.key" >/dev/null 2>&1
  else
    dd if=/dev/urandom of="$d/munge/munge.key" bs=1024 count=1 status=none
  fi
  chmod 600 "$d/munge/munge.key"
  munged --force --socket="$d/munge/munge.socket" --key-file="$d/munge/munge.key" \
    --pid-file="$d/munge/munged.pid" --log-file="$d/munge/munged.log" --seed-file="$d/munge/munged.seed" \
    || skip "munged did not start: $(tail -3 "$d/munge/munged.log" 2>/dev/null)"
}

write_conf() {
  local d=$1 cpus=${SLURM_LOCAL_CPUS:-2} mem_mb
  mem_mb=$(awk '/MemTotal/ {printf "%d", $2 / 1024 * 0.9}' /proc/meminfo)
  mkdir -p "$d/state" "$d/spool"
  cat > "$d/slurm.conf" <<EOF
ClusterName=navidrive-local
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$d/munge/munge.socket
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SlurmdParameters=config_overrides
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$d/jobcomp.log
StateSaveLocation=$d/state
SlurmdSpoolDir=$d/spool
SlurmctldPidFile=$d/slurmctld.pid
SlurmdPidFile=$d/slurmd.pid
SlurmctldLogFile=$d/slurmctld.log
SlurmdLogFile=$d/slurmd.log
ReturnToService=2
MpiDefault=none
# Schedule a submitted batch job at once (the default waits up to 3 s to batch submissions).
SchedulerParameters=batch_sched_delay=0
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
}

# Waits until the node accepts jobs.
wait_ready() {
  local d=$1 state=""
  for _ in $(seq 1 60); do
    state=$(SLURM_CONF=$d/slurm.conf sinfo -h -n "$host" -o %T 2>/dev/null || true)
    case $state in idle*|mixed*|allocated*) return 0 ;; esac
    sleep 0.5
  done
  skip "the node did not become idle within 30 s (state '$state'); slurmctld.log: $(tail -3 "$d/slurmctld.log" 2>/dev/null) slurmd.log: $(tail -3 "$d/slurmd.log" 2>/dev/null)"
}

start() {
  local d
  check_prerequisites
  d=$(mkdir -p "$1" && cd "$1" && pwd)
  host=$(hostname -s)
  start_munge "$d"
  write_conf "$d"
  # Foreground daemons backgrounded here, so their pids are ours to stop.
  slurmctld -D -i -f "$d/slurm.conf" > "$d/slurmctld.out" 2>&1 &
  echo $! > "$d/slurmctld.bgpid"
  slurmd -D -N "$host" -f "$d/slurm.conf" > "$d/slurmd.out" 2>&1 &
  echo $! > "$d/slurmd.bgpid"
  wait_ready "$d"
  echo "slurm_local: cluster up in $d (node $host, $(SLURM_CONF=$d/slurm.conf sinfo -h -o %c) CPUs)" >&2
}

stop_pid() {  # stop_pid PIDFILE
  [ -f "$1" ] || return 0
  local pid
  pid=$(cat "$1")
  kill "$pid" 2>/dev/null || true
  for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  kill -9 "$pid" 2>/dev/null || true
  rm -f "$1"
}

stop() {
  local d=$1
  [ -f "$d/slurm.conf" ] || return 0
  if [ -f "$d/slurmctld.bgpid" ]; then
    SLURM_CONF=$d/slurm.conf scancel --full --quiet --user "$(id -un)" 2>/dev/null || true
    # Give the job steps a moment to end before their slurmd goes.
    for _ in $(seq 1 50); do
      [ -z "$(SLURM_CONF=$d/slurm.conf squeue -h -o %i 2>/dev/null)" ] && break
      sleep 0.2
    done
  fi
  stop_pid "$d/slurmd.bgpid"
  stop_pid "$d/slurmctld.bgpid"
  stop_pid "$d/munge/munged.pid"
}

case ${1:-} in
  start)
    [ $# -eq 2 ] || { echo "usage: $0 start DIR" >&2; exit 2; }
    # A start that fails half way stops what it had started.
    trap 'rc=$?; [ $rc -eq 0 ] || stop "$(cd "$2" && pwd)"; exit $rc' EXIT
    start "$2"
    ;;
  stop) [ $# -eq 2 ] || { echo "usage: $0 stop DIR" >&2; exit 2; }; stop "$(cd "$2" && pwd)" ;;
  env) [ $# -eq 2 ] || { echo "usage: $0 env DIR" >&2; exit 2; }; echo "export SLURM_CONF=$(cd "$2" && pwd)/slurm.conf" ;;
  run)
    shift
    [ $# -ge 1 ] || { echo "usage: $0 run CMD [ARGS...]" >&2; exit 2; }
    check_prerequisites
    dir=$(mktemp -d /tmp/slurm-local.XXXXXX)
    # The cluster goes even when CMD fails, make is interrupted, or the start itself skips.
    trap 'stop "$dir"; rm -rf "$dir"' EXIT
    trap 'exit 130' INT TERM
    start "$dir"
    export SLURM_CONF=$dir/slurm.conf SLURM_LOCAL_DIR=$dir
    rc=0
    "$@" || rc=$?
    exit "$rc"
    ;;
  *) echo "usage: $0 start DIR | stop DIR | env DIR | run CMD [ARGS...]" >&2; exit 2 ;;
esac
