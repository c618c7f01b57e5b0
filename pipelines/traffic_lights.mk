# Can the Driver read the Navigator at all? A controlled positive for the reasoning ablation
# (pipelines/reasoning.mk): synthetic trainval scenes where the future is decided by something
# the Navigator sees and the ego's past does not show, a traffic light ahead that turns red (a
# second later the ego brakes to a stop at the line) or stays green (it drives on).
#
#   make -f pipelines/traffic_lights.mk BIN=build/bin [OUT=out/traffic-lights] -j2
#   make -f pipelines/traffic_lights.mk table
#
# The stages:
#   * nusc-synth --preset trainval --traffic-lights LIGHTS: the official 700 train / 150 val
#     scene names, a share LIGHTS of them approaching a light (half turn red, half stay green;
#     before a red light's braking starts, the two are the same motion), the others the usual
#     kinds; DATAROOT/traffic_lights.csv lists every keyframe of those scenes;
#   * train and val clips (nusc-slice, agents within RADIUS m: the light is seen from afar), and
#     the event clips: the val keyframes with a light ahead within EVENT_RANGE_M whose braking
#     has not begun and where the ego moves, the light red (braking within a second) or staying
#     green (nusc-slice --sample-tokens);
#   * leak-free commands (command-labeler --source past-heading: the endpoint rule would say
#     "Decelerate Stop" for the red lights and tell every variant the answer), the grounded
#     Navigator's text (navi-gen: "The traffic light ahead is red, 57 m away. ... Decelerate and
#     stop at the red traffic light"), the controls fitted to the train clips (action-fit);
#   * per variant a Driver trained from scratch on the train clips (the recipe's model, action
#     targets), predicting the event clips:
#       with_reason   (a) reasoning + command
#       command_only  (b) command, no reasoning
#       other_reason  (c) reasoning of a clip of another scene + command (driver-sft
#                         --reason-from other-scene: the same texts, their information gone)
#       reason_only   (d) reasoning, no command
#     and the ego-MLP; eval-l2 scores them all on the event clips with paired bootstraps.
# Every stage runs through navi-stage (pipelines/common.mk): a second make runs nothing.

.PHONY: all table clean
.SECONDARY:

TL_DIR := $(dir $(lastword $(MAKEFILE_LIST)))
include $(TL_DIR)common.mk

OUT ?= out/traffic-lights
all: $(OUT)/report.manifest.json
# PRESET=mini (10 scenes, splits mini_train / mini_val) makes a plumbing run of a minute.
PRESET ?= trainval
$(call check_choice,PRESET,trainval mini)
TRAIN_SPLIT := $(if $(filter mini,$(PRESET)),mini_train,train)
VAL_SPLIT := $(if $(filter mini,$(PRESET)),mini_val,val)
VERSION := v1.0-$(PRESET)
SYNTH_SEED ?= 0
SAMPLES ?= 24
AGENTS ?= 24
LIGHTS ?= 0.5
RADIUS ?= 80
EVENT_RANGE_M ?= 75
SEED ?= 0
EPOCHS ?= 8
LM_FLAGS ?= --width 128 --layers 4 --heads 4 --vocab-size 768 --batch-size 16 --grad-accum 1 --threads 1 \
  --target actions --lr 1.5e-3 --epochs $(EPOCHS)
MLP_FLAGS ?= --model mlp --no-reason --epochs 30 --batch-size 32 --grad-accum 1 --lr 2e-3 --threads 1
PREDICT_FLAGS ?= --k 6 --samples 64 --temperature 1 --top-p 1 --max-step-m 25 --threads 1
BOOTSTRAP ?= 1000

include $(TL_DIR)reasoning_variants.mk

SYN := $(OUT)/synth
comma := ,

# --- the dataset ------------------------------------------------------------------------------
$(SYN)/traffic_lights.csv: FORCE
	@mkdir -p $(OUT)
	$(call run,synth,$(OUT)/synth.manifest.json,,$(SYN),\
	  $(BIN)/nusc-synth -q --out $(SYN) --overwrite --preset $(PRESET) --samples-per-scene $(SAMPLES) \
	  --agents $(AGENTS) --traffic-lights $(LIGHTS) --no-sweeps --seed $(SYNTH_SEED))

# The event keyframes: light ahead within EVENT_RANGE_M, no braking yet, the ego moving, and the
# light red (it turned red under a second ago: the ego will brake) or in a scene where it stays
# green (the ego drives on). A red scene's keyframes before it turns are left out: what decides
# their future is not yet visible.
$(OUT)/events.txt: $(SYN)/traffic_lights.csv FORCE
	$(call run,events,$@.manifest.json,$<,$@,\
	  sh -c "awk -F$(comma) 'NR > 1 && \$$4 > 0 && \$$4 <= $(EVENT_RANGE_M) && \$$6 == 0 && \$$5 > 1 && (\$$3 ~ /red/ || \$$7 == 0) { print \$$1 }' $< > $@.tmp && mv $@.tmp $@")

split_of = $(if $(filter train,$(1)),$(TRAIN_SPLIT),$(VAL_SPLIT))
$(OUT)/train/clips.arrow $(OUT)/val/clips.arrow: $(OUT)/%/clips.arrow: $(SYN)/traffic_lights.csv FORCE
	@mkdir -p $(dir $@)
	$(call run,slice-$*,$@.manifest.json,$(SYN),$@,\
	  $(BIN)/nusc-slice -q --dataroot $(SYN) --version $(VERSION) --split $(call split_of,$*) \
	  --agent-radius-m $(RADIUS) --out $@)

$(OUT)/events/clips.arrow: $(SYN)/traffic_lights.csv $(OUT)/events.txt FORCE
	@mkdir -p $(dir $@)
	$(call run,slice-events,$@.manifest.json,$(SYN) $(OUT)/events.txt,$@,\
	  $(BIN)/nusc-slice -q --dataroot $(SYN) --version $(VERSION) --split $(VAL_SPLIT) --agent-radius-m $(RADIUS) \
	  --sample-tokens $(OUT)/events.txt --out $@)

$(OUT)/%/commands.arrow: $(OUT)/%/clips.arrow FORCE
	$(call run,label-$*,$@.manifest.json,$<,$@,$(BIN)/command-labeler -q --clips $< --source past-heading --out $@)

$(OUT)/%/reasons.arrow: $(OUT)/%/clips.arrow $(OUT)/%/commands.arrow FORCE
	$(call run,navigate-$*,$@.manifest.json,$(deps),$@,\
	  $(BIN)/navi-gen -q --clips $< --commands $(OUT)/$*/commands.arrow --out $@)

$(OUT)/%/actions.arrow: $(OUT)/%/clips.arrow FORCE
	$(call run,fit-$*,$@.manifest.json,$<,$@,$(BIN)/action-fit -q --clips $< --out $@)

# --- the Drivers ------------------------------------------------------------------------------
train_inputs := $(foreach f,clips commands reasons actions,$(OUT)/train/$(f).arrow)
val_inputs := $(foreach f,clips commands reasons actions,$(OUT)/val/$(f).arrow)
event_inputs := $(foreach f,clips commands reasons,$(OUT)/events/$(f).arrow)

define TRAIN_RULE
$(OUT)/$(1)/model.manifest.json: $(train_inputs) $(val_inputs) FORCE
	@mkdir -p $(OUT)/$(1)
	$$(call run,train-$(1),$$@,$(train_inputs) $(val_inputs),$(OUT)/$(1)/model,\
	  $(BIN)/driver-sft -q train $(foreach f,clips commands reasons actions,--$(f) $(OUT)/train/$(f).arrow) \
	  $(foreach f,clips commands reasons actions,--val-$(f) $(OUT)/val/$(f).arrow) \
	  $(LM_FLAGS) $(FLAGS_$(1)) --seed $(SEED) --out $(OUT)/$(1)/model)
endef
# A variant with MODEL_OF_<name> trains nothing: it predicts with that variant's model and its own
# PREDICT_FLAGS_<name> (reasoning_variants.mk: dropout_no_reason).
define PREDICT_RULE
$(OUT)/$(1)/predictions.arrow: $(OUT)/$(2)/model.manifest.json $(event_inputs) FORCE
	@mkdir -p $(OUT)/$(1)
	$$(call run,predict-$(1),$$@.manifest.json,$(OUT)/$(2)/model $(event_inputs),$$@,\
	  $(BIN)/driver-sft -q predict --model $(OUT)/$(2)/model \
	  $(foreach f,clips commands reasons,--$(f) $(OUT)/events/$(f).arrow) $(PREDICT_FLAGS) $(PREDICT_FLAGS_$(1)) \
	  --seed $(SEED) --out $$@)
endef
$(foreach v,$(VARIANTS),$(if $(MODEL_OF_$(v)),,$(eval $(call TRAIN_RULE,$(v)))))
$(foreach v,$(VARIANTS),$(eval $(call PREDICT_RULE,$(v),$(or $(MODEL_OF_$(v)),$(v)))))

$(OUT)/mlp/model.manifest.json: $(OUT)/train/clips.arrow $(OUT)/train/commands.arrow FORCE
	@mkdir -p $(OUT)/mlp
	$(call run,train-mlp,$@,$(deps),$(OUT)/mlp/model,\
	  $(BIN)/driver-sft -q train --clips $(OUT)/train/clips.arrow --commands $(OUT)/train/commands.arrow \
	  $(MLP_FLAGS) --seed $(SEED) --out $(OUT)/mlp/model)

$(OUT)/mlp/predictions.arrow: $(OUT)/mlp/model.manifest.json $(OUT)/events/clips.arrow $(OUT)/events/commands.arrow FORCE
	$(call run,predict-mlp,$@.manifest.json,$(OUT)/mlp/model $(OUT)/events/clips.arrow $(OUT)/events/commands.arrow,$@,\
	  $(BIN)/driver-sft -q predict --model $(OUT)/mlp/model --clips $(OUT)/events/clips.arrow \
	  --commands $(OUT)/events/commands.arrow --out $@)

# --- scoring ----------------------------------------------------------------------------------
MODELS := $(VARIANTS) mlp
PREDICTIONS := $(foreach m,$(MODELS),$(OUT)/$(m)/predictions.arrow)

$(OUT)/report.manifest.json: $(OUT)/events/clips.arrow $(OUT)/events/commands.arrow $(PREDICTIONS) FORCE
	$(call run,eval,$@,$(deps),$(OUT)/report,$(call score_models,$(OUT)/events))

table: $(OUT)/report.manifest.json
	@cat $(OUT)/report/report.md

clean:
	rm -rf $(OUT)
