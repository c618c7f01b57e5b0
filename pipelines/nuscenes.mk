# nuScenes dataroot -> clips -> commands -> Navigator reasoning -> actions -> Driver -> L2 report.
#
#   make -f pipelines/nuscenes.mk DATAROOT=/data/nuscenes VERSION=v1.0-trainval \
#        TRAIN_SPLIT=train VAL_SPLIT=val NAVIGATOR=grounded DRIVER=small OUT=out/trainval -j2
#
# Every stage runs through navi-stage, which keeps a manifest next to each output (tool version,
# exact command, tool and input content hashes, output hashes) and reruns the command only when
# one of those changed: touching a file reruns nothing; changing one parameter reruns exactly that
# stage and, as its output changes, what is downstream. make's timestamps cannot see a changed
# parameter, so every stage depends on FORCE and navi-stage alone decides (a check costs one
# hash of the inputs). A failed stage stops make (and leaves no manifest, so the next run retries).
#
# Per-sample stages (navi-gen, action-fit) can run as SHARDS independent parts (--shard I/N;
# `make -j` runs them in parallel, EXECUTOR=slurm as one array job: pipelines/slurm.mk) merged by
# `shard cat --out` into exactly the file an unsharded run writes.

DATAROOT    ?= $(error set DATAROOT to a nuScenes dataroot)
VERSION     ?= v1.0-mini
TRAIN_SPLIT ?= mini_train
VAL_SPLIT   ?= mini_val
# Ego state: auto (CAN bus where present, else ego-pose finite differences), can_bus, ego_pose.
EGO_STATE   ?= auto
# More nusc-slice switches, e.g. --drop-heading-jumps (leave out windows spanning a pose flip).
SLICE_FLAGS ?=
# Navigator: grounded (embedded, no GPU) | replay (REPLAY_TRAIN / REPLAY_VAL JSONL) | openai
# (ENDPOINT, MODEL) | none.
NAVIGATOR   ?= grounded
REPLAY_TRAIN ?=
REPLAY_VAL  ?=
ENDPOINT    ?= http://localhost:8000/v1
MODEL       ?=
NAVI_FLAGS  ?=
ACTION_MODE ?= consistent
# Driver: tiny | small (transformer presets) | mlp (ego-MLP baseline) | none (baselines only).
DRIVER      ?= tiny
DRIVER_FLAGS ?=
# More driver-sft predict switches, e.g. --samples 24 (K candidates chosen from 24 samples).
PREDICT_FLAGS ?=
# A reference Driver trained and scored beside DRIVER on the same shards: mlp (the ego-MLP) or
# empty for none; REFERENCE_FLAGS are its driver-sft train switches.
REFERENCE   ?=
REFERENCE_FLAGS ?= --model mlp --no-reason --epochs 20
K           ?= 6
SHARDS      ?= 1
OUT         ?= out/nuscenes
BIN         ?= build/bin

SPLITS := train val
# Explicit scene lists (comma-separated) override the splits, e.g. a scene-level hold-out:
#   TRAIN_SCENES=$$(build/bin/nusc-slice scenes --split train --every 7 --invert)
#   VAL_SCENES=$$(build/bin/nusc-slice scenes --split train --every 7)
TRAIN_SCENES ?=
VAL_SCENES  ?=
split_scenes = $(if $(filter train,$(1)),$(TRAIN_SCENES),$(VAL_SCENES))
split_flags = $(if $(call split_scenes,$(1)),--scenes $(call split_scenes,$(1)),\
  --split $(if $(filter train,$(1)),$(TRAIN_SPLIT),$(VAL_SPLIT)))
TABLES := $(DATAROOT)/$(VERSION)

# STAGE, FORCE, deps, the run macro and check_choice.
include $(dir $(lastword $(MAKEFILE_LIST)))common.mk

# The choices above, checked before anything runs. NAVIGATORS: navi-gen's --backend names
# (lib/navi/registry.cc) and none.
NAVIGATORS := grounded replay openai none
EGO_STATES := auto can_bus ego_pose
ACTION_MODES := consistent paper
DRIVERS := tiny small mlp none
$(call check_choice,NAVIGATOR,$(NAVIGATORS))
$(call check_choice,EGO_STATE,$(EGO_STATES))
$(call check_choice,ACTION_MODE,$(ACTION_MODES))
ifndef NUSCENES_UPSTREAM_ONLY
$(call check_choice,DRIVER,$(DRIVERS))
ifneq ($(filter-out mlp,$(REFERENCE)),)
$(error REFERENCE='$(REFERENCE)' is not a reference Driver: use mlp, or leave it empty for none)
endif
endif

.PHONY: clips commands reasons actions

# NUSCENES_UPSTREAM_ONLY=1 (set by pipelines/ablations.mk, which includes this file): only the
# stages up to action-fit, whose outputs the including DAG trains its own Drivers on.
ifndef NUSCENES_UPSTREAM_ONLY
.PHONY: all model predictions report table clean navidrive-jsonl
all: table
endif

# --- slice: one clips shard per split ---------------------------------------------------------
$(OUT)/%/clips.arrow: $(TABLES)/scene.json FORCE
	@mkdir -p $(@D)
	$(call run,slice-$*,$@.manifest.json,$(TABLES),$@,\
	  $(BIN)/nusc-slice -q --dataroot $(DATAROOT) --version $(VERSION) $(call split_flags,$*) \
	  --ego-state $(EGO_STATE) $(SLICE_FLAGS) --out $@,$(DATAROOT)/can_bus)

# --- label ------------------------------------------------------------------------------------
$(OUT)/%/commands.arrow: $(OUT)/%/clips.arrow FORCE
	$(call run,label-$*,$@.manifest.json,$<,$@,$(BIN)/command-labeler -q --clips $< --out $@)

# --- per-sample stages, optionally in SHARDS parts --------------------------------------------
PARTS := $(shell seq 0 $$(($(SHARDS) - 1)))

# navi-gen flags per NAVIGATOR ($(1): the split). NAVIGATOR=none trains and scores without
# reasoning; its reasons shards are built only when asked for (`make reasons`), by grounded.
replay_jsonl = $(if $(filter train,$(1)),$(REPLAY_TRAIN),$(REPLAY_VAL))
navi_flags_grounded = --backend grounded
navi_flags_none = --backend grounded
navi_flags_replay = --backend replay --replay $(call replay_jsonl,$(1))
navi_flags_openai = --backend openai --endpoint $(ENDPOINT) --model $(MODEL)
navi_backend_flags = $(call navi_flags_$(NAVIGATOR),$(1))
navi_inputs = $(if $(filter replay,$(NAVIGATOR)),$(call replay_jsonl,$(1)))

ifeq ($(SHARDS),1)
$(OUT)/%/reasons.arrow: $(OUT)/%/clips.arrow $(OUT)/%/commands.arrow FORCE
	$(call run,navi-$*,$@.manifest.json,$(deps) $(call navi_inputs,$*),$@,\
	  $(BIN)/navi-gen -q --clips $< --commands $(word 2,$^) --dataroot $(DATAROOT) $(call navi_backend_flags,$*) \
	  $(NAVI_FLAGS) --out $@)

$(OUT)/%/actions.arrow: $(OUT)/%/clips.arrow FORCE
	$(call run,actions-$*,$@.manifest.json,$<,$@,$(BIN)/action-fit -q --clips $< --mode $(ACTION_MODE) --out $@)
else
define part_rules
.PRECIOUS: $$(OUT)/%/parts/reasons.$(1).arrow $$(OUT)/%/parts/actions.$(1).arrow
$$(OUT)/%/parts/reasons.$(1).arrow: $$(OUT)/%/clips.arrow $$(OUT)/%/commands.arrow FORCE
	@mkdir -p $$(@D)
	$$(call run_part,navi-$$*-$(1),$$@.manifest.json,$$(deps) $$(call navi_inputs,$$*),$$@,\
	  $$(BIN)/navi-gen -q --clips $$< --commands $$(word 2,$$^) --dataroot $$(DATAROOT) \
	  $$(call navi_backend_flags,$$*) $$(NAVI_FLAGS) --shard $(1)/$$(SHARDS) --out $$@)

$$(OUT)/%/parts/actions.$(1).arrow: $$(OUT)/%/clips.arrow FORCE
	@mkdir -p $$(@D)
	$$(call run_part,actions-$$*-$(1),$$@.manifest.json,$$<,$$@,\
	  $$(BIN)/action-fit -q --clips $$< --mode $$(ACTION_MODE) --shard $(1)/$$(SHARDS) --out $$@)
endef
$(foreach i,$(PARTS),$(eval $(call part_rules,$(i))))

.SECONDEXPANSION:
$(OUT)/%/reasons.arrow: $$(foreach i,$$(PARTS),$(OUT)/%/parts/reasons.$$(i).arrow) FORCE
	$(call run_merge,merge-reasons-$*,$@.manifest.json,$(deps),$@,$(BIN)/shard -q cat --out $@ $(deps))
$(OUT)/%/actions.arrow: $$(foreach i,$$(PARTS),$(OUT)/%/parts/actions.$$(i).arrow) FORCE
	$(call run_merge,merge-actions-$*,$@.manifest.json,$(deps),$@,$(BIN)/shard -q cat --out $@ $(deps))
endif

clips: $(foreach s,$(SPLITS),$(OUT)/$(s)/clips.arrow)
commands: $(foreach s,$(SPLITS),$(OUT)/$(s)/commands.arrow)
reasons: $(foreach s,$(SPLITS),$(OUT)/$(s)/reasons.arrow)
actions: $(foreach s,$(SPLITS),$(OUT)/$(s)/actions.arrow)

ifndef NUSCENES_UPSTREAM_ONLY
# --- Driver -----------------------------------------------------------------------------------
USE_REASONS := $(filter-out none,$(NAVIGATOR))
train_inputs := $(OUT)/train/clips.arrow $(OUT)/train/commands.arrow $(if $(USE_REASONS),$(OUT)/train/reasons.arrow) \
  $(OUT)/train/actions.arrow
val_inputs := $(OUT)/val/clips.arrow $(OUT)/val/commands.arrow $(if $(USE_REASONS),$(OUT)/val/reasons.arrow)
driver_model_flags = $(if $(filter mlp,$(DRIVER)),--model mlp,--preset $(DRIVER))

# Directory outputs (model, report) are tracked through their manifests.
$(OUT)/model.manifest.json: $(train_inputs) $(val_inputs) $(OUT)/val/actions.arrow FORCE
	$(call run,train,$@,$(train_inputs) $(val_inputs) $(OUT)/val/actions.arrow,$(OUT)/model,\
	  $(BIN)/driver-sft -q train --clips $(OUT)/train/clips.arrow --commands $(OUT)/train/commands.arrow \
	  $(if $(USE_REASONS),--reasons $(OUT)/train/reasons.arrow) --actions $(OUT)/train/actions.arrow \
	  --val-clips $(OUT)/val/clips.arrow --val-commands $(OUT)/val/commands.arrow \
	  $(if $(USE_REASONS),--val-reasons $(OUT)/val/reasons.arrow) --val-actions $(OUT)/val/actions.arrow \
	  $(driver_model_flags) $(DRIVER_FLAGS) --out $(OUT)/model)

$(OUT)/val/predictions.arrow: $(OUT)/model.manifest.json $(val_inputs) FORCE
	$(call run,predict,$@.manifest.json,$(OUT)/model $(val_inputs),$@,\
	  $(BIN)/driver-sft -q predict --model $(OUT)/model --clips $(OUT)/val/clips.arrow \
	  --commands $(OUT)/val/commands.arrow $(if $(USE_REASONS),--reasons $(OUT)/val/reasons.arrow) \
	  --k $(K) $(PREDICT_FLAGS) --out $@)

# --- reference Driver (REFERENCE=mlp): trained and scored beside DRIVER ------------------------
ifneq ($(REFERENCE),)
$(OUT)/model-$(REFERENCE).manifest.json: $(train_inputs) $(val_inputs) FORCE
	$(call run,train-$(REFERENCE),$@,$(train_inputs) $(val_inputs),$(OUT)/model-$(REFERENCE),\
	  $(BIN)/driver-sft -q train --clips $(OUT)/train/clips.arrow --commands $(OUT)/train/commands.arrow \
	  --val-clips $(OUT)/val/clips.arrow --val-commands $(OUT)/val/commands.arrow $(REFERENCE_FLAGS) \
	  --out $(OUT)/model-$(REFERENCE))

$(OUT)/val/predictions-$(REFERENCE).arrow: $(OUT)/model-$(REFERENCE).manifest.json $(val_inputs) FORCE
	$(call run,predict-$(REFERENCE),$@.manifest.json,$(OUT)/model-$(REFERENCE) $(val_inputs),$@,\
	  $(BIN)/driver-sft -q predict --model $(OUT)/model-$(REFERENCE) --clips $(OUT)/val/clips.arrow \
	  --commands $(OUT)/val/commands.arrow --out $@)
endif

# --- eval ------------------------------------------------------------------------------------
PREDICTIONS := $(if $(filter-out none,$(DRIVER)),$(OUT)/val/predictions.arrow)
REFERENCE_PREDICTIONS := $(if $(REFERENCE),$(OUT)/val/predictions-$(REFERENCE).arrow)
eval_inputs := $(OUT)/val/clips.arrow $(OUT)/val/commands.arrow $(if $(USE_REASONS),$(OUT)/val/reasons.arrow) \
  $(PREDICTIONS) $(REFERENCE_PREDICTIONS)

$(OUT)/report.manifest.json: $(eval_inputs) FORCE
	$(call run,eval,$@,$(deps),$(OUT)/report,\
	  $(BIN)/eval-l2 -q --clips $(OUT)/val/clips.arrow --commands $(OUT)/val/commands.arrow \
	  $(if $(USE_REASONS),--reasons $(OUT)/val/reasons.arrow) $(if $(PREDICTIONS),--predictions $(PREDICTIONS) --name driver-$(DRIVER)) \
	  $(if $(REFERENCE),--predictions $(REFERENCE_PREDICTIONS) --name ego-$(REFERENCE)) \
	  --dataroot $(DATAROOT) --out $(OUT)/report)

# The Driver dataset in the paper's released record layout (drops into its Python trainer).
$(OUT)/%/navidrive.jsonl: $(OUT)/%/clips.arrow $(OUT)/%/commands.arrow $(if $(USE_REASONS),$(OUT)/%/reasons.arrow) \
  $(OUT)/%/actions.arrow FORCE
	$(call run,export-$*,$@.manifest.json,$(deps),$@,\
	  $(BIN)/nusc-slice -q export-navidrive --clips $< --commands $(OUT)/$*/commands.arrow \
	  $(if $(USE_REASONS),--reasons $(OUT)/$*/reasons.arrow) --actions $(OUT)/$*/actions.arrow --out $@)

navidrive-jsonl: $(foreach s,$(SPLITS),$(OUT)/$(s)/navidrive.jsonl)
model: $(OUT)/model.manifest.json
predictions: $(PREDICTIONS) $(REFERENCE_PREDICTIONS)
report: $(OUT)/report.manifest.json

table: $(OUT)/report.manifest.json
	@cat $(OUT)/report/report.md

clean:
	rm -rf $(OUT)
endif
