# Does the Navigator help? The paper's Table 3 on real VLM reasoning, with the row it left out,
# as one DAG: every record scored out of fold by a Driver fine-tuned with and without the text.
#
#   make -f pipelines/reasoning.mk BIN=build/bin [OUT=out/reasoning] [COMMAND_SOURCE=endpoint] -j2
#
# Upstream, built once:
#   * the records (default: the 1,311 Gemini records of 55 train scenes), imported with
#     --dataroot (scene names for the folds) and the command rule COMMAND_SOURCE: endpoint (the
#     paper's, from the 6 s endpoint: it leaks the future) or past-heading (leak-free);
#   * a pretrained Driver: the 700 traj-train scenes minus every scene of the records
#     (driver-sft split --val-scenes-of), labelled by the same rule, without reasoning, on
#     action targets, with a tokenizer that also learned prose from TOKENIZER_RECORDS (the
#     released Qwen3-VL mini records: another model's reasoning, none of the scored texts);
#   * the ego-MLP on the same pretraining clips, scored on every record.
# Then FOLDS scene-level folds of the records (driver-sft split --folds), and per fold and variant
# a fine-tune of the pretrained Driver (train --init) on the fold's other scenes and a predict on
# its own; each variant's folds are joined (shard cat --union --out), so every record has one
# out-of-fold prediction, and one eval-l2 report compares them all with paired bootstraps:
#   with_reason     (a) reasoning + command
#   command_only    (b) command, no reasoning
#   other_reason    (c) reasoning of a clip of another scene + command: the same texts, their
#                       information about the clip gone (driver-sft --reason-from other-scene)
#   reason_only     (d) reasoning, no command
#   mlp, and eval-l2's cv and ca_yr
# and, with JOINT_VARIANTS (below), the other recipe: one Driver per fold trained from scratch on
# the pretraining clips and the records together with reasoning dropout.
# `make table` prints the report. Every stage runs through navi-stage
# (pipelines/common.mk): a second make runs nothing.

.PHONY: all table joint clean
.SECONDARY:
# A stage that writes several shards is a grouped target (&:, GNU make 4.3): one run writes them all.

REASONING_DIR := $(dir $(lastword $(MAKEFILE_LIST)))
include $(REASONING_DIR)common.mk

OUT ?= out/reasoning
all: $(OUT)/report.manifest.json
DATA ?= ../shared/data
RECORDS ?= $(DATA)/navidrive-reasons/nuscenes_reasons_gemini_train.jsonl
TOKENIZER_RECORDS ?= $(DATA)/navidrive-reasons/nuscenes_reasons_mini_Qwen_8B.jsonl
DATAROOT ?= $(DATA)/nuscenes-traj-train
VERSION ?= v1.0-trainval
COMMAND_SOURCE ?= endpoint
$(call check_choice,COMMAND_SOURCE,endpoint past-heading)
FOLDS ?= 5
FOLD_SEED ?= 1
SEED ?= 0
# The pretrained model: the action recipe's (docs/driver.md), PRE_EPOCHS epochs.
PRE_EPOCHS ?= 8
LM_FLAGS ?= --width 128 --layers 4 --heads 4 --vocab-size 768 --batch-size 16 --grad-accum 1 --threads 1 \
  --target actions
PRE_FLAGS ?= $(LM_FLAGS) --no-reason --lr 1.5e-3 --epochs $(PRE_EPOCHS)
# Every fine-tune (--init keeps the pretrained architecture and tokenizer).
FT_FLAGS ?= --batch-size 16 --grad-accum 1 --threads 1 --target actions --lr 5e-4 --epochs 6
MLP_FLAGS ?= --model mlp --no-reason --epochs 30 --batch-size 32 --grad-accum 1 --lr 2e-3 --threads 1
PREDICT_FLAGS ?= --k 6 --samples 64 --temperature 1 --top-p 1 --max-step-m 25 --threads 1
BOOTSTRAP ?= 1000

include $(REASONING_DIR)reasoning_variants.mk
FOLD_IDS := $(shell seq 0 $$(($(FOLDS) - 1)))

REC := $(OUT)/records
PRE := $(OUT)/pretrain
rec_shards := $(foreach f,clips commands reasons actions,$(REC)/$(f).arrow)

# --- the records, the tokenizer's prose ------------------------------------------------------
$(rec_shards) &: FORCE
	@mkdir -p $(REC)
	$(call run,import,$(REC)/import.manifest.json,$(RECORDS) $(DATAROOT)/$(VERSION),$(rec_shards),\
	  $(BIN)/nusc-slice -q import-navidrive $(RECORDS) --dataroot $(DATAROOT) --version $(VERSION) \
	  --command-source $(COMMAND_SOURCE) --out $(REC))

tokenizer_text := $(foreach f,clips commands reasons actions,$(OUT)/tokenizer-text/$(f).arrow)
$(tokenizer_text) &: FORCE
	@mkdir -p $(OUT)/tokenizer-text
	$(call run,import-tokenizer-text,$(OUT)/tokenizer-text/import.manifest.json,$(TOKENIZER_RECORDS),$(tokenizer_text),\
	  $(BIN)/nusc-slice -q import-navidrive $(TOKENIZER_RECORDS) --out $(OUT)/tokenizer-text)

# --- pretraining: the traj-train scenes the records do not hold -------------------------------
$(PRE)/clips.arrow: FORCE
	@mkdir -p $(PRE)
	$(call run,pre-slice,$@.manifest.json,$(DATAROOT)/$(VERSION),$@,\
	  $(BIN)/nusc-slice -q --dataroot $(DATAROOT) --version $(VERSION) --split train --drop-heading-jumps --out $@)

$(PRE)/commands.arrow: $(PRE)/clips.arrow FORCE
	$(call run,pre-label,$@.manifest.json,$(deps),$@,\
	  $(BIN)/command-labeler -q --clips $< --source $(COMMAND_SOURCE) --out $@)

pre_split := $(foreach p,train val,$(foreach f,clips commands,$(PRE)/split/$(p)_$(f).arrow))
$(pre_split) &: $(PRE)/clips.arrow $(PRE)/commands.arrow $(REC)/clips.arrow FORCE
	$(call run,pre-split,$(PRE)/split.manifest.json,$(deps),$(pre_split),\
	  $(BIN)/driver-sft -q split $(PRE)/clips.arrow $(PRE)/commands.arrow --val-scenes-of $(REC)/clips.arrow \
	  --out-dir $(PRE)/split)

$(PRE)/split/train_actions.arrow: $(PRE)/split/train_clips.arrow FORCE
	$(call run,pre-fit,$@.manifest.json,$(deps),$@,$(BIN)/action-fit -q --clips $< --out $@)

$(PRE)/model.manifest.json: $(PRE)/split/train_clips.arrow $(PRE)/split/train_commands.arrow \
    $(PRE)/split/train_actions.arrow $(OUT)/tokenizer-text/reasons.arrow FORCE
	$(call run,pretrain,$@,$(deps),$(PRE)/model,\
	  $(BIN)/driver-sft -q train --clips $(PRE)/split/train_clips.arrow --commands $(PRE)/split/train_commands.arrow \
	  --actions $(PRE)/split/train_actions.arrow --tokenizer-reasons $(OUT)/tokenizer-text/reasons.arrow \
	  $(PRE_FLAGS) --seed $(SEED) --out $(PRE)/model)

$(OUT)/mlp/model.manifest.json: $(PRE)/split/train_clips.arrow $(PRE)/split/train_commands.arrow FORCE
	@mkdir -p $(OUT)/mlp
	$(call run,train-mlp,$@,$(deps),$(OUT)/mlp/model,\
	  $(BIN)/driver-sft -q train --clips $(PRE)/split/train_clips.arrow --commands $(PRE)/split/train_commands.arrow \
	  $(MLP_FLAGS) --seed $(SEED) --out $(OUT)/mlp/model)

$(OUT)/mlp/predictions.arrow: $(OUT)/mlp/model.manifest.json $(REC)/clips.arrow $(REC)/commands.arrow FORCE
	$(call run,predict-mlp,$@.manifest.json,$(OUT)/mlp/model $(REC)/clips.arrow $(REC)/commands.arrow,$@,\
	  $(BIN)/driver-sft -q predict --model $(OUT)/mlp/model --clips $(REC)/clips.arrow \
	  --commands $(REC)/commands.arrow --out $@)

# --- folds ------------------------------------------------------------------------------------
fold_dir = $(OUT)/fold-$(1)
fold_shards = $(foreach p,train val,$(foreach f,clips commands reasons actions,$(call fold_dir,$(1))/$(p)_$(f).arrow))

define FOLD_RULES
$(call fold_shards,$(1)) &: $(rec_shards) FORCE
	@mkdir -p $(call fold_dir,$(1))
	$$(call run,split-fold-$(1),$(call fold_dir,$(1))/split.manifest.json,$(rec_shards),$(call fold_shards,$(1)),\
	  $(BIN)/driver-sft -q split $(rec_shards) --folds $(FOLDS) --fold $(1) --seed $(FOLD_SEED) --out-dir $(call fold_dir,$(1)))
endef
$(foreach f,$(FOLD_IDS),$(eval $(call FOLD_RULES,$(f))))

# $(1) variant, $(2) fold
define VARIANT_RULES
$(call fold_dir,$(2))/$(1)/model.manifest.json: $(call fold_shards,$(2)) $(PRE)/model.manifest.json FORCE
	@mkdir -p $(call fold_dir,$(2))/$(1)
	$$(call run,train-$(1)-$(2),$$@,$(call fold_shards,$(2)) $(PRE)/model,$(call fold_dir,$(2))/$(1)/model,\
	  $(BIN)/driver-sft -q train --init $(PRE)/model $(foreach f,clips commands reasons actions,\
	  --$(f) $(call fold_dir,$(2))/train_$(f).arrow --val-$(f) $(call fold_dir,$(2))/val_$(f).arrow) \
	  $(FT_FLAGS) $(FLAGS_$(1)) --seed $(SEED) --out $(call fold_dir,$(2))/$(1)/model)

$(call fold_dir,$(2))/$(1)/predictions.arrow: $(call fold_dir,$(2))/$(1)/model.manifest.json FORCE
	$$(call run,predict-$(1)-$(2),$$@.manifest.json,$(call fold_dir,$(2))/$(1)/model $(call fold_shards,$(2)),$$@,\
	  $(BIN)/driver-sft -q predict --model $(call fold_dir,$(2))/$(1)/model \
	  $(foreach f,clips commands reasons,--$(f) $(call fold_dir,$(2))/val_$(f).arrow) $(PREDICT_FLAGS) \
	  --seed $(SEED) --out $$@)
endef
$(foreach v,$(VARIANTS),$(foreach f,$(FOLD_IDS),$(eval $(call VARIANT_RULES,$(v),$(f)))))

variant_parts = $(foreach f,$(FOLD_IDS),$(call fold_dir,$(f))/$(1)/predictions.arrow)
define MERGE_RULES
$(OUT)/$(1)/predictions.arrow: $(call variant_parts,$(1)) FORCE
	@mkdir -p $(OUT)/$(1)
	$$(call run,merge-$(1),$$@.manifest.json,$(call variant_parts,$(1)),$$@,\
	  $(BIN)/shard -q cat --union --out $$@ $(call variant_parts,$(1)))
endef
$(foreach v,$(VARIANTS),$(eval $(call MERGE_RULES,$(v))))

# --- the joint recipe: one Driver per fold from scratch, the pretraining clips and the records ---
# JOINT_VARIANTS="joint_dropout joint_no_reason" adds them to the report (default: none). Per fold,
# one model trained from scratch like the pretrained one (PRE_EPOCHS, the same flags) on the
# pretraining clips, which have no reasoning (navi-gen --backend none), joined with the fold's
# training records (shard cat --union --common-columns: the records carry fewer columns), with
# --reason --reason-dropout JOINT_DROPOUT: each text left out with that probability.
# joint_dropout predicts with the records' text, joint_no_reason the same model without it.
JOINT_VARIANTS ?=
JOINT_DROPOUT ?= 0.5
JOINT_FLAGS ?= $(LM_FLAGS) --reason --reason-dropout $(JOINT_DROPOUT) --command --lr 1.5e-3 --epochs $(PRE_EPOCHS)
PREDICT_FLAGS_joint_dropout ?=
PREDICT_FLAGS_joint_no_reason ?= --no-reason

$(PRE)/split/train_reasons.arrow: $(PRE)/split/train_clips.arrow FORCE
	$(call run,pre-reasons,$@.manifest.json,$(deps),$@,$(BIN)/navi-gen -q --clips $< --backend none --out $@)

joint_dir = $(call fold_dir,$(1))/joint
joint_train = $(foreach f,clips commands reasons actions,$(call joint_dir,$(1))/train_$(f).arrow)

# $(1) fold, $(2) shard kind
define JOINT_DATA_RULES
$(call joint_dir,$(1))/train_$(2).arrow: $(PRE)/split/train_$(2).arrow $(call fold_shards,$(1)) FORCE
	@mkdir -p $(call joint_dir,$(1))
	$$(call run,joint-$(2)-$(1),$$@.manifest.json,$(PRE)/split/train_$(2).arrow $(call fold_dir,$(1))/train_$(2).arrow,$$@,\
	  $(BIN)/shard -q cat --union --common-columns --out $$@ $(PRE)/split/train_$(2).arrow $(call fold_dir,$(1))/train_$(2).arrow)
endef

# $(1) fold
define JOINT_RULES
$(call joint_dir,$(1))/model.manifest.json: $(call joint_train,$(1)) $(call fold_shards,$(1)) \
    $(OUT)/tokenizer-text/reasons.arrow FORCE
	$$(call run,train-joint-$(1),$$@,$(call joint_train,$(1)) $(call fold_shards,$(1)) $(OUT)/tokenizer-text/reasons.arrow,\
	  $(call joint_dir,$(1))/model,\
	  $(BIN)/driver-sft -q train $(foreach f,clips commands reasons actions,--$(f) $(call joint_dir,$(1))/train_$(f).arrow \
	  --val-$(f) $(call fold_dir,$(1))/val_$(f).arrow) --tokenizer-reasons $(OUT)/tokenizer-text/reasons.arrow \
	  $(JOINT_FLAGS) --seed $(SEED) --out $(call joint_dir,$(1))/model)
endef

# $(1) variant, $(2) fold
define JOINT_PREDICT_RULES
$(call fold_dir,$(2))/$(1)/predictions.arrow: $(call joint_dir,$(2))/model.manifest.json FORCE
	@mkdir -p $(call fold_dir,$(2))/$(1)
	$$(call run,predict-$(1)-$(2),$$@.manifest.json,$(call joint_dir,$(2))/model $(call fold_shards,$(2)),$$@,\
	  $(BIN)/driver-sft -q predict --model $(call joint_dir,$(2))/model \
	  $(foreach f,clips commands reasons,--$(f) $(call fold_dir,$(2))/val_$(f).arrow) $(PREDICT_FLAGS) \
	  $(PREDICT_FLAGS_$(1)) --seed $(SEED) --out $$@)
endef

$(foreach f,$(FOLD_IDS),$(foreach k,clips commands reasons actions,$(eval $(call JOINT_DATA_RULES,$(f),$(k)))))
$(foreach f,$(FOLD_IDS),$(eval $(call JOINT_RULES,$(f))))
$(foreach v,$(JOINT_VARIANTS),$(foreach f,$(FOLD_IDS),$(eval $(call JOINT_PREDICT_RULES,$(v),$(f)))))
$(foreach v,$(JOINT_VARIANTS),$(eval $(call MERGE_RULES,$(v))))
# `make joint`: the joint variants' merged predictions alone (no report).
joint: $(foreach v,$(JOINT_VARIANTS),$(OUT)/$(v)/predictions.arrow)

# --- scoring ----------------------------------------------------------------------------------
MODELS := $(VARIANTS) $(JOINT_VARIANTS) mlp
PREDICTIONS := $(foreach m,$(MODELS),$(OUT)/$(m)/predictions.arrow)

$(OUT)/report.manifest.json: $(REC)/clips.arrow $(REC)/commands.arrow $(PREDICTIONS) FORCE
	$(call run,eval,$@,$(deps),$(OUT)/report,$(call score_models,$(REC)))

# The report's tables: every entry's L2 in both conventions, min-of-6 and single, and the paired
# bootstraps of every pair (with_reason against command_only and other_reason among them).
table: $(OUT)/report.manifest.json
	@cat $(OUT)/report/report.md

clean:
	rm -rf $(OUT)
