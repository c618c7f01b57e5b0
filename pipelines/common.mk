# Shared by the make DAGs in pipelines/ (nuscenes.mk, ablations.mk): every stage runs through
# navi-stage, which keeps a manifest next to its output (tool version, exact command, tool and
# input content hashes, output hashes) and reruns the command only when one of those changed.
# make's timestamps cannot see a changed parameter, so every stage depends on FORCE and navi-stage
# alone decides (a check costs one hash of the inputs).

BIN ?= build/bin
STAGE = @$(BIN)/navi-stage

.PHONY: FORCE
.DELETE_ON_ERROR:
# FORCE must not become the including file's default goal.
common_mk_goal := $(.DEFAULT_GOAL)
FORCE:
.DEFAULT_GOAL := $(common_mk_goal)
# The prerequisites of a rule without FORCE.
deps = $(filter-out FORCE,$^)

# $(call run,NAME,MANIFEST,INPUTS,OUTPUTS,COMMAND...[,OPTIONAL_INPUTS])
stage_args = --name $(1) --manifest $(2) $(foreach f,$(3),--in $(f)) $(foreach f,$(6),--optional-in $(f)) \
  $(foreach f,$(4),--out $(f)) -- $(5)
run = $(STAGE) $(stage_args)
# $(call score_models,CLIPS_DIR): the eval-l2 command of the ablation DAGs' one report: every
# name in MODELS with its OUT/NAME/predictions.arrow, against CLIPS_DIR's clips and commands.
score_models = $(BIN)/eval-l2 -q --clips $(1)/clips.arrow --commands $(1)/commands.arrow --baseline cv \
  --bootstrap $(BOOTSTRAP) --no-figures $(foreach m,$(MODELS),--predictions $(OUT)/$(m)/predictions.arrow --name $(m)) \
  --out $(OUT)/report
# The parts of a sharded per-sample stage (stage names ending in -<part>) and the stage merging
# them: ordinary stages here; EXECUTOR=slurm makes the parts one array job.
run_part = $(run)
run_merge = $(run)

# $(call check_choice,VARIABLE,ALLOWED...): stops make, before any stage runs, when a choice
# variable holds anything but exactly one of the allowed words, instead of letting a recipe fall
# through to some default.
check_choice = $(if $(and $(filter 1,$(words $($(1)))),$(filter $(2),$($(1)))),,\
  $(error $(1)=$($(1)) is not a known choice; expected one of: $(2)))

# EXECUTOR: local (every stage runs here) | slurm (stages submitted to Slurm: pipelines/slurm.mk).
EXECUTOR ?= local
$(call check_choice,EXECUTOR,local slurm)
ifeq ($(EXECUTOR),slurm)
include $(dir $(lastword $(MAKEFILE_LIST)))slurm.mk
endif
