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
run = $(STAGE) --name $(1) --manifest $(2) $(foreach f,$(3),--in $(f)) $(foreach f,$(6),--optional-in $(f)) \
  $(foreach f,$(4),--out $(f)) -- $(5)
