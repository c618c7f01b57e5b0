#!/usr/bin/env bash
# One pipeline stage on Slurm, for EXECUTOR=slurm (pipelines/slurm.mk explains the design).
#
#   slurm_stage.sh run   OPTIONS -- NAVI_STAGE ARGS...   a stage: submitted as one job, waited for
#   slurm_stage.sh part  OPTIONS --queue Q -- NAVI_STAGE ARGS...
#                        a part of a sharded stage (its name ends in -I, I its part number): queued
#                        in the file Q for the merge's array job
#   slurm_stage.sh merge OPTIONS --queue Q... -- NAVI_STAGE ARGS...
#                        the stage merging the parts: the queued parts as one array job, then this
#                        stage as a job that waits for it (--dependency=afterok), both waited for
# OPTIONS: --logs DIR (job scripts and logs), --sbatch ARG (repeat: passed to sbatch as is).
#
# navi-stage decides here, on the submit host, whether the stage must run (navi-stage --check):
# a stage that is up to date is never submitted; it runs navi-stage locally instead, which only
# logs "up to date" and refreshes the outputs' mtimes. The job itself runs the very navi-stage
# command a local run runs, so it writes the same outputs and the same manifest. Outputs, logs
# and manifests must be on storage the submit host and the compute nodes share.
set -uo pipefail

die() { echo "$*" >&2; exit 1; }

mode=${1:-}
shift || true
logs=""
queues=()
sbatch_args=()
while [ $# -gt 0 ]; do
  case $1 in
    --logs) logs=$2; shift 2 ;;
    --queue) queues+=("$2"); shift 2 ;;
    --sbatch) sbatch_args+=("$2"); shift 2 ;;
    --) shift; break ;;
    *) die "slurm_stage.sh: unknown option $1" ;;
  esac
done
[ $# -gt 0 ] && [ -n "$logs" ] || die "usage: slurm_stage.sh run|part|merge --logs DIR [--sbatch ARG]... [--queue FILE]... -- NAVI_STAGE ARGS..."
stage_cmd=("$@")

# The stage's --name, from navi-stage's arguments.
stage_name() {
  local prev=""
  for a in "$@"; do
    [ "$a" = "--" ] && break
    [ "$prev" = "--name" ] && { echo "$a"; return; }
    prev=$a
  done
  echo stage
}
name=$(stage_name "${stage_cmd[@]}")
mkdir -p "$logs" || die "$name: cannot create the Slurm log directory $logs"

# Exit 0: up to date; 3: must run (the reason in $reason); anything else is navi-stage's error.
check() {
  reason=$("${stage_cmd[0]}" --check "${stage_cmd[@]:1}")
}

# Runs navi-stage locally for a stage that is up to date: it logs so and refreshes the mtimes.
run_up_to_date() { exec "${stage_cmd[@]}"; }

# The words, shell-quoted, space-separated (nothing for no words).
quoted() { local a; for a in "$@"; do printf ' %q' "$a"; done; }

# write_job FILE -- CMD...: a job script running CMD and recording its exit code beside the log,
# so the submit host learns it without Slurm accounting.
write_job() {
  local file=$1; shift 2
  {
    echo "#!/usr/bin/env bash"
    echo "# navidrive stage $name, written by pipelines/slurm_stage.sh"
    echo "cmd=($(quoted "$@") )"
    echo 'echo "$(hostname -s): ${cmd[*]}" >&2'
    echo '"${cmd[@]}"; rc=$?'
    printf 'echo $rc > %q/"$SLURM_JOB_NAME.$SLURM_JOB_ID.rc"\n' "$logs"
    echo 'exit $rc'
  } > "$file"
}

# submit OUTVAR SBATCH_ARGS...: submits, stores the job id in OUTVAR; a refused submission fails
# the stage with sbatch's own message.
submit() {
  local -n id_out=$1; shift
  local err
  command -v sbatch >/dev/null || die "$name: EXECUTOR=slurm needs Slurm's sbatch, squeue and scancel on PATH"
  err=$(mktemp)
  if ! id_out=$(sbatch --parsable "${sbatch_args[@]}" "$@" 2> "$err"); then
    echo "$name: sbatch refused the job: $(cat "$err")" >&2
    rm -f "$err"
    exit 1
  fi
  cat "$err" >&2  # sbatch's warnings
  rm -f "$err"
  id_out=${id_out%%;*}  # --parsable prints "id[;cluster]"
  submitted+=("$id_out")
}

submitted=()
cancel() {
  [ ${#submitted[@]} -eq 0 ] || scancel "${submitted[@]}" 2>/dev/null
  echo "$name: interrupted; cancelled Slurm job(s) ${submitted[*]}" >&2
  exit 130
}
trap cancel INT TERM HUP

# Polls squeue until none of the submitted jobs (array tasks included) is queued or running, at
# a tenth of the time waited so far (0.5 s at least, SLURM_POLL_MAX_S at most): a job is seen to
# end at most ~10 % after it did, and a long one costs slurmctld a query every 15 s.
# (sbatch --wait sleeps 2 s, then 8 s, then 32 s between its checks.)
wait_jobs() {
  local ids start=$EPOCHREALTIME out
  ids=$(IFS=,; echo "${submitted[*]}")
  while true; do
    if out=$(squeue -h -j "$ids" -o %i 2>&1); then
      [ -z "$out" ] && return 0
    elif [[ $out == *"Invalid job id"* ]]; then
      return 0  # gone from slurmctld's memory: finished long ago
    else
      echo "$name: squeue failed ($out); retrying" >&2
    fi
    sleep "$(awk -v s="$start" -v n="$EPOCHREALTIME" -v m="${SLURM_POLL_MAX_S:-15}" \
      'BEGIN {d = (n - s) / 10; if (d < 0.5) d = 0.5; if (d > m) d = m; print d}')"
  done
}

# job_status LABEL JOB_ID LOG RC_FILE: 0 when the job's command succeeded; otherwise says why,
# names the log, shows its end, and returns 1.
job_status() {
  local label=$1 id=$2 log=$3 rcfile=$4 rc="" state
  # The exit code may take a moment to show on shared storage.
  for _ in $(seq 1 20); do [ -s "$rcfile" ] && break; sleep 0.5; done
  [ -s "$rcfile" ] && rc=$(cat "$rcfile")
  [ "$rc" = 0 ] && return 0
  if [ -n "$rc" ]; then
    echo "$label: Slurm job $id failed with exit code $rc; log: $log" >&2
  else
    state=$(scontrol show job -o "$id" 2>/dev/null | grep -o 'JobState=[^ ]* Reason=[^ ]*' | head -1)
    echo "$label: Slurm job $id ended without running to completion (${state:-no state left in slurmctld}); log: $log" >&2
  fi
  [ -f "$log" ] && tail -n 20 "$log" | sed 's/^/  | /' >&2
  return 1
}

# submit_stage [SBATCH_ARGS...]: this stage as one job; sets $job_id.
submit_stage() {
  write_job "$logs/$name.sbatch" -- "${stage_cmd[@]}"
  # Job ids restart with a new slurmctld state: no exit code of an earlier job may pass for this one's.
  rm -f "$logs/$name".*.rc
  submit job_id --job-name="$name" --output="$logs/$name.%j.log" "$@" "$logs/$name.sbatch"
  echo "$name: running ($reason) as Slurm job $job_id, log: $logs/$name.$job_id.log" >&2
}

run_stage() {
  check
  case $? in
    0) run_up_to_date ;;
    3) ;;
    *) exit 1 ;;
  esac
  submit_stage
  wait_jobs
  job_status "$name" "$job_id" "$logs/$name.$job_id.log" "$logs/$name.$job_id.rc" || exit 1
}

queue_part() {
  [ ${#queues[@]} -eq 1 ] || die "$name: part needs one --queue file"
  [[ $name =~ -([0-9]+)$ ]] || die "$name: a part's stage name must end in -<part number>"
  local index=${BASH_REMATCH[1]}
  check
  case $? in
    0) rm -f "${queues[0]}"; run_up_to_date ;;
    3) ;;
    *) exit 1 ;;
  esac
  mkdir -p "$(dirname "${queues[0]}")"
  {
    printf 'part_name=%q\npart_index=%q\npart_reason=%q\n' "$name" "$index" "$reason"
    echo "part_sbatch=($(quoted "${sbatch_args[@]}") )"
    echo "part_cmd=($(quoted "${stage_cmd[@]}") )"
  } > "${queues[0]}.tmp" && mv "${queues[0]}.tmp" "${queues[0]}"
  echo "$name: queued ($reason) for the array job of its merge" >&2
}

# The queued parts as one array job (array index = part number); sets $array_id, $array_name,
# and the parallel arrays part_names / part_indices.
submit_parts() {
  local q script cases="" own_sbatch=("${sbatch_args[@]}")
  part_names=(); part_indices=()
  for q in "${queued[@]}"; do
    # shellcheck disable=SC1090
    source "$q"
    part_names+=("$part_name"); part_indices+=("$part_index")
    cases+="  $part_index) cmd=($(quoted "${part_cmd[@]}") ) ;;"$'\n'
    echo "$part_name: running ($part_reason) as a task of an array job" >&2
  done
  array_name=${part_names[0]%-*}
  script="$logs/$array_name.sbatch"
  {
    echo "#!/usr/bin/env bash"
    echo "# navidrive parts of $name, written by pipelines/slurm_stage.sh"
    echo 'case $SLURM_ARRAY_TASK_ID in'
    printf '%s' "$cases"
    echo '  *) echo "no part $SLURM_ARRAY_TASK_ID" >&2; exit 2 ;;'
    echo 'esac'
    echo 'echo "$(hostname -s): ${cmd[*]}" >&2'
    echo '"${cmd[@]}"; rc=$?'
    printf 'echo $rc > %q/"$SLURM_JOB_NAME.${SLURM_ARRAY_JOB_ID}_$SLURM_ARRAY_TASK_ID.rc"\n' "$logs"
    echo 'exit $rc'
  } > "$script"
  # The parts' own sbatch arguments (a GPU for navi-gen) go to the array, not to the merge.
  sbatch_args=("${part_sbatch[@]}")
  rm -f "$logs/$array_name".*.rc
  submit array_id --job-name="$array_name" --array="$(IFS=,; echo "${part_indices[*]}")" \
    --output="$logs/$array_name.%A_%a.log" "$script"
  sbatch_args=("${own_sbatch[@]}")
  rm -f "${queued[@]}"
}

merge_stage() {
  queued=()
  for q in "${queues[@]}"; do [ -f "$q" ] && queued+=("$q"); done
  [ ${#queued[@]} -gt 0 ] || { run_stage; exit 0; }
  submit_parts
  reason="after its parts"
  # kill-on-invalid-dep: a failed part cancels the merge instead of leaving it pending forever.
  submit_stage --dependency="afterok:$array_id" --kill-on-invalid-dep=yes
  wait_jobs
  local i failed=0
  for i in "${!part_indices[@]}"; do
    local task="${array_id}_${part_indices[$i]}"
    job_status "${part_names[$i]}" "$task" "$logs/$array_name.$task.log" "$logs/$array_name.$task.rc" || failed=1
  done
  [ $failed -eq 0 ] || { echo "$name: not run, its parts failed" >&2; exit 1; }
  job_status "$name" "$job_id" "$logs/$name.$job_id.log" "$logs/$name.$job_id.rc" || exit 1
}

case $mode in
  run) run_stage ;;
  part) queue_part ;;
  merge) merge_stage ;;
  *) die "slurm_stage.sh: mode must be run, part or merge, not '$mode'" ;;
esac
