# The paper's ablations as one DAG: the Driver's inputs and targets switched on and off, every
# variant trained and scored on the same upstream shards.
#   Table 3 analog: Navigator reasoning / command / front-camera image in the prompt, on and off.
#   Table 2 analog: waypoint vs (a, kappa) action targets.
#   References: the ego-MLP ("is ego status all you need") and constant velocity.
#
# Upstream, built once and shared by every variant:
#   * default: the paper's released mini records (195 train / 49 val, real Qwen3-VL-8B
#     reasoning), imported by `nusc-slice import-navidrive` into OUT/{train,val}/{clips,
#     commands,reasons,actions}.arrow;
#   * DATAROOT=DIR: the stages of nuscenes.mk instead (slice -> label -> navi-gen -> action-fit,
#     with its VERSION, TRAIN_SPLIT/VAL_SPLIT or TRAIN_SCENES/VAL_SCENES, NAVIGATOR, SHARDS ...).
# Then one driver-sft train + predict per variant and one eval-l2 report (bootstrap 95 % CIs,
# paired p-values) over all of them, turned into OUT/table.md by ablations_table.py.
#
#   make -f pipelines/ablations.mk BIN=build/bin [OUT=out/ablations]
#   make -f pipelines/ablations.mk DATAROOT=out/demo/dataroot OUT=out/abl-synth   # synthetic fixture
#   make -f pipelines/ablations.mk FLAGS_no_command='--reason --no-command --seed 2'  # reruns one variant
#   make -f pipelines/ablations.mk INIT=traj-model DRIVER_FLAGS='--epochs 3 --batch-size 8 --grad-accum 1 --lr 5e-4'
#                                          # every variant fine-tuned from a trained trajectory model
#
# Every stage runs through navi-stage (pipelines/common.mk), as in nuscenes.mk: a second make runs
# nothing, changing one variant's flags reruns that variant's train and predict and the report.
#
# Image variants need every train and val record's CAM_FRONT image under IMAGES_DATAROOT (default:
# DATAROOT). The shared data holds the images of scene-0916 only (25 of the 49 val records, none
# of the train records), so on the released records the image variants cannot run; the nusc-synth
# fixture renders images and runs them all.
#
# The released val set is 49 clips (two scenes): read the bootstrap CIs, not the third decimal.

.PHONY: all ablations table clean
all: table
# Keep what the pattern rules make (shards, model manifests): nothing here is intermediate.
.SECONDARY:

ABLATIONS_DIR := $(dir $(lastword $(MAKEFILE_LIST)))
OUT ?= out/ablations
BIN ?= build/bin
DATAROOT ?=
SPLITS := train val

ifeq ($(DATAROOT),)
# --- upstream: the released records ----------------------------------------------------------
include $(ABLATIONS_DIR)common.mk
DATA ?= ../shared/data/navidrive-reasons
TRAIN_JSONL ?= $(DATA)/nuscenes_reasons_mini_Qwen_8B.jsonl
VAL_JSONL ?= $(DATA)/nuscenes_reasons_mini_val_Qwen_8B.jsonl
IMAGES_DATAROOT ?=
jsonl = $(if $(filter train,$(1)),$(TRAIN_JSONL),$(VAL_JSONL))
import_outputs = $(foreach f,clips commands reasons actions,$(OUT)/$(1)/$(f).arrow)

# One import writes the four shards of a split (a multi-target pattern rule: one recipe run).
$(OUT)/%/clips.arrow $(OUT)/%/commands.arrow $(OUT)/%/reasons.arrow $(OUT)/%/actions.arrow: FORCE
	@mkdir -p $(OUT)/$*
	$(call run,import-$*,$(OUT)/$*/import.manifest.json,$(call jsonl,$*),$(call import_outputs,$*),\
	  $(BIN)/nusc-slice -q import-navidrive $(call jsonl,$*) --out $(OUT)/$*)
else
# --- upstream: nuscenes.mk's stages up to action-fit -----------------------------------------
NUSCENES_UPSTREAM_ONLY := 1
include $(ABLATIONS_DIR)nuscenes.mk
ifeq ($(NAVIGATOR),none)
$(error the ablations need Navigator reasoning: NAVIGATOR=none has none)
endif
IMAGES_DATAROOT ?= $(DATAROOT)
endif

# --- variants ---------------------------------------------------------------------------------
# variant -> driver-sft train flags (the switches of Table 3 / Table 2); DRIVER_FLAGS go to every
# transformer variant, a reference's FLAGS_<name> are all it gets.
FLAGS_full            ?= --reason --command --no-image --target waypoints
FLAGS_no_reason       ?= --no-reason --command --no-image --target waypoints
FLAGS_no_command      ?= --reason --no-command --no-image --target waypoints
FLAGS_ego_only        ?= --no-reason --no-command --no-image --target waypoints
FLAGS_actions         ?= --reason --command --no-image --target actions
FLAGS_full_image      ?= --reason --command --image --target waypoints
FLAGS_no_reason_image ?= --no-reason --command --image --target waypoints
FLAGS_image_only      ?= --no-reason --no-command --image --target waypoints
FLAGS_mlp             ?= --model mlp --no-reason --epochs 200 --batch-size 32 --lr 2e-3
# The tiny transformer, sized so the whole run on the released records stays within ~20 minutes
# on two CPU cores (6 transformer trainings + predictions).
DRIVER_FLAGS ?= --preset tiny --context 1024 --vocab-size 1024 --epochs 8 --batch-size 8 --grad-accum 1 --lr 3e-3
PREDICT_FLAGS ?=
K ?= 6
# A trained Driver LM directory every transformer variant fine-tunes from (driver-sft train
# --init: its architecture and tokenizer replace DRIVER_FLAGS' model flags), e.g. a model trained
# on ../shared/data/nuscenes-traj-train; an input of every variant's train stage.
INIT ?=
BOOTSTRAP ?= 1000

TEXT_VARIANTS := full no_reason no_command ego_only actions
IMAGE_VARIANTS := full_image no_reason_image image_only
VARIANTS ?= $(TEXT_VARIANTS) $(if $(IMAGES_DATAROOT),$(IMAGE_VARIANTS))
REFERENCES ?= mlp
MODELS := $(VARIANTS) $(REFERENCES)

is_image = $(filter --image,$(FLAGS_$(1)))
variant_flags = $(if $(filter $(1),$(REFERENCES)),,$(DRIVER_FLAGS) $(if $(INIT),--init $(INIT))) $(FLAGS_$(1))
init_inputs = $(if $(filter $(1),$(REFERENCES)),,$(INIT))
# The images a variant reads are inputs of its stages (hashed like the shards).
image_inputs = $(if $(call is_image,$(1)),$(IMAGES_DATAROOT)/samples/CAM_FRONT)
dataroot_flag = $(if $(call is_image,$(1)),--dataroot $(IMAGES_DATAROOT))

TR := $(OUT)/train
VA := $(OUT)/val
train_inputs := $(TR)/clips.arrow $(TR)/commands.arrow $(TR)/reasons.arrow $(TR)/actions.arrow
val_inputs := $(VA)/clips.arrow $(VA)/commands.arrow $(VA)/reasons.arrow $(VA)/actions.arrow

# Directory outputs (models, report) are tracked through their manifests.
$(OUT)/%/model.manifest.json: $(train_inputs) $(val_inputs) FORCE
	@mkdir -p $(OUT)/$*
	$(call run,train-$*,$@,$(deps) $(call image_inputs,$*) $(call init_inputs,$*),$(OUT)/$*/model,\
	  $(BIN)/driver-sft -q train --clips $(TR)/clips.arrow --commands $(TR)/commands.arrow \
	  --reasons $(TR)/reasons.arrow --actions $(TR)/actions.arrow --val-clips $(VA)/clips.arrow \
	  --val-commands $(VA)/commands.arrow --val-reasons $(VA)/reasons.arrow --val-actions $(VA)/actions.arrow \
	  $(call dataroot_flag,$*) $(call variant_flags,$*) --out $(OUT)/$*/model)

$(OUT)/%/predictions.arrow: $(OUT)/%/model.manifest.json $(val_inputs) FORCE
	$(call run,predict-$*,$@.manifest.json,$(OUT)/$*/model $(val_inputs) $(call image_inputs,$*),$@,\
	  $(BIN)/driver-sft -q predict --model $(OUT)/$*/model --clips $(VA)/clips.arrow \
	  --commands $(VA)/commands.arrow --reasons $(VA)/reasons.arrow $(call dataroot_flag,$*) \
	  --k $(K) $(PREDICT_FLAGS) --out $@)

# --- scoring ----------------------------------------------------------------------------------
PREDICTIONS := $(foreach m,$(MODELS),$(OUT)/$(m)/predictions.arrow)

$(OUT)/report.manifest.json: $(VA)/clips.arrow $(VA)/commands.arrow $(PREDICTIONS) FORCE
	$(call run,eval,$@,$(deps),$(OUT)/report,$(call score_models,$(VA)))

$(OUT)/table.md: $(OUT)/report.manifest.json $(ABLATIONS_DIR)ablations_table.py FORCE
	$(call run,table,$@.manifest.json,$(OUT)/report/report.json $(ABLATIONS_DIR)ablations_table.py \
	  $(foreach m,$(MODELS),$(OUT)/$(m)/model/config.json),$@,\
	  python3 $(ABLATIONS_DIR)ablations_table.py --report $(OUT)/report/report.json \
	  $(foreach m,$(MODELS),--model $(m)=$(OUT)/$(m)/model/config.json) --out $@)

ablations: $(OUT)/table.md
table: $(OUT)/table.md
	@cat $<

clean:
	rm -rf $(OUT)
