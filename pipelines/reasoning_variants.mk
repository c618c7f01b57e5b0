# The reasoning ablation's variants, shared by reasoning.mk (real records) and traffic_lights.mk
# (the controlled positive): the Driver flags of each, by name.
#   with_reason   (a) reasoning + command
#   command_only  (b) command, no reasoning
#   other_reason  (c) reasoning of a clip of another scene + command: the same texts, their
#                     information about the clip gone (driver-sft --reason-from other-scene)
#   reason_only   (d) reasoning, no command
# and, by name in VARIANTS only:
#   dropout_reason    reasoning + command, each training example's text left out with
#                     probability 0.5 (driver-sft train --reason-dropout): one model that learns
#                     to drive with the text and without it
#   dropout_no_reason dropout_reason's model predicting without the text (predict --no-reason;
#                     traffic_lights.mk only)
FLAGS_with_reason  ?= --reason --command
FLAGS_command_only ?= --no-reason --command
FLAGS_other_reason ?= --reason --reason-from other-scene --command
FLAGS_reason_only  ?= --reason --no-command
FLAGS_dropout_reason ?= --reason --reason-dropout 0.5 --command
MODEL_OF_dropout_no_reason ?= dropout_reason
PREDICT_FLAGS_dropout_no_reason ?= --no-reason
VARIANTS ?= with_reason command_only other_reason reason_only
