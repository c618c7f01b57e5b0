# The main job: a synthetic nuScenes dataroot from nusc-synth (the bundled fixture: 40 scenes, the
# first 10 with the v1.0-mini names, camera images, CAN bus), then the whole nuscenes.mk DAG on it
# with the embedded grounded Navigator, the tiny Driver and the ego-MLP beside it.
#
#   make -f pipelines/demo.mk            # OUT=out/demo
#   make -f pipelines/demo.mk DRIVER=mlp NAVIGATOR=none REFERENCE=
#
# The Driver recipe: 38 train scenes (912 windows), the 2 mini_val scenes (48 windows) held out; the
# tiny preset with its ego-status encoder, no Navigator text in the prompt (no clip of this fixture
# has a future that only the text tells, and with the text the Driver scores worse: docs/results.md,
# "The main job"; pipelines/traffic_lights.mk is where it helps), action targets (acceleration,
# curvature: integrated from the current speed, so a sample cannot leave the road at 2 s), 20 epochs
# of batches of 16 on one thread (two threads are slower at this size), and 6 candidates chosen
# from 24 samples. On the fixture it beats constant velocity and ca_yr on the min-of-6 and on the
# single trajectory (docs/results.md, "The main job").

OUT ?= out/demo
BIN ?= build/bin
SYNTH_FLAGS ?= --scenes 40 --seed 0 --preset mini
DATAROOT := $(OUT)/dataroot
VERSION := v1.0-mini
TRAIN_SPLIT := mini_train
VAL_SPLIT := mini_val
# nusc-synth names scenes past the 10 mini ones scene-2000, scene-2001, ...: they are in no split.
MINI_TRAIN_SCENES := scene-0061 scene-0553 scene-0655 scene-0757 scene-0796 scene-1077 scene-1094 scene-1100
EXTRA_SCENES := $(foreach i,$(shell seq 2000 2029),scene-$(i))
comma := ,
empty :=
space := $(empty) $(empty)
TRAIN_SCENES ?= $(subst $(space),$(comma),$(MINI_TRAIN_SCENES) $(EXTRA_SCENES))
VAL_SCENES ?= scene-0103,scene-0916
DRIVER_FLAGS ?= --no-reason --target actions --epochs 20 --batch-size 16 --grad-accum 1 --lr 3e-3 --threads 1
PREDICT_FLAGS ?= --samples 24
REFERENCE ?= $(if $(filter none,$(DRIVER)),,mlp)

include $(dir $(lastword $(MAKEFILE_LIST)))nuscenes.mk

$(DATAROOT)/$(VERSION)/scene.json: FORCE
	@mkdir -p $(OUT)
	$(call run,synth,$(OUT)/dataroot.manifest.json,,$(DATAROOT),\
	  $(BIN)/nusc-synth -q --out $(DATAROOT) --overwrite $(SYNTH_FLAGS))
