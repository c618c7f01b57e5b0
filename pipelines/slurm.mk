# EXECUTOR=slurm (included by pipelines/common.mk): the same DAGs (nuscenes.mk, demo.mk,
# ablations.mk) with every stage that must run submitted to Slurm instead of run here.
#
#   make -f pipelines/nuscenes.mk EXECUTOR=slurm SHARDS=16 -j32 DATAROOT=... OUT=/shared/out \
#        SLURM_PARTITION=gpu SLURM_TIME=04:00:00 SLURM_GRES_NAVI=gpu:1
#
# Design: make and navi-stage still decide, on the submit host, what must run. Each stage's
# recipe calls pipelines/slurm_stage.sh, which asks `navi-stage --check` first: a stage that is up
# to date is not submitted (a second make submits nothing). One that must run becomes a job whose
# script is the very navi-stage command a local run executes, so it writes the same outputs and
# the same manifest, byte for byte; the recipe waits for the job (polling squeue) and fails, naming
# the job's log, when the job fails. make's own ordering is the dependency between single stages;
# run make with -j (as many as the stages that may be queued at once) so independent stages are
# in the queue together.
# Sharded per-sample stages (SHARDS=N: navi-gen, action-fit): each part's recipe only queues its
# command when it must run; the merge's recipe submits the queued parts as one array job (array
# index = part number) and the merge (`shard cat`) as a job with --dependency=afterok on it and
# --kill-on-invalid-dep, and waits for both. driver-sft predict has no --shard, so it is one job.
#
# Shared storage: OUT, BIN, the inputs and SLURM_LOGS must be visible at the same paths on the
# submit host and on the compute nodes (jobs start in make's working directory).

# Job logs (OUT/slurm-logs/<stage>.<job id>.log; array tasks <stage>.<array id>_<part>.log), the
# job scripts (<stage>.sbatch) and the parts queued for an array job.
SLURM_LOGS ?= $(OUT)/slurm-logs
SLURM_PARTITION ?=
SLURM_ACCOUNT ?=
# Per job: wall time (sbatch --time), CPUs (--cpus-per-task), memory (--mem).
SLURM_TIME ?=
SLURM_CPUS ?=
SLURM_MEM ?=
# GPU requests (sbatch --gres), e.g. gpu:1, for navi-gen (a local VLM) and for driver-sft.
SLURM_GRES_NAVI ?=
SLURM_GRES_DRIVER ?=
# More sbatch arguments for every job, e.g. --qos=long --constraint=a100; and per tool, e.g.
# SLURM_FLAGS_driver-sft=--time=12:00:00 (later arguments win).
SLURM_FLAGS ?=

SLURM_STAGE := $(dir $(lastword $(MAKEFILE_LIST)))slurm_stage.sh

# The tool a stage runs ($(5) of the run macro starts with it).
slurm_tool = $(notdir $(firstword $(1)))
slurm_gres = $(if $(filter navi-gen,$(1)),$(SLURM_GRES_NAVI),$(if $(filter driver-sft,$(1)),$(SLURM_GRES_DRIVER)))
slurm_sbatch = $(if $(SLURM_PARTITION),--partition=$(SLURM_PARTITION)) $(if $(SLURM_ACCOUNT),--account=$(SLURM_ACCOUNT)) \
  $(if $(SLURM_TIME),--time=$(SLURM_TIME)) $(if $(SLURM_CPUS),--cpus-per-task=$(SLURM_CPUS)) \
  $(if $(SLURM_MEM),--mem=$(SLURM_MEM)) $(if $(call slurm_gres,$(1)),--gres=$(call slurm_gres,$(1))) \
  $(SLURM_FLAGS) $(SLURM_FLAGS_$(1))
slurm_opts = --logs $(SLURM_LOGS) $(foreach a,$(call slurm_sbatch,$(call slurm_tool,$(5))),--sbatch $(a))
# Where a part's command waits for its merge's array job.
slurm_queue = $(SLURM_LOGS)/queue/$(subst /,+,$(1))

run = @$(SLURM_STAGE) run $(slurm_opts) -- $(BIN)/navi-stage $(stage_args)
run_part = @$(SLURM_STAGE) part $(slurm_opts) --queue $(call slurm_queue,$(4)) -- $(BIN)/navi-stage $(stage_args)
run_merge = @$(SLURM_STAGE) merge $(slurm_opts) $(foreach f,$(3),--queue $(call slurm_queue,$(f))) -- \
  $(BIN)/navi-stage $(stage_args)
