navidrive_test(eval_test SOURCES metrics_test.cc inputs_test.cc report_test.cc robustness_test.cc paper_import_test.cc real_data_test.cc
                       single_pairs_test.cc coverage_test.cc comfort_test.cc
               LIBS navidrive_eval navidrive_shard nlohmann_json::nlohmann_json)
# driver-sft score is eval's scoring in driver's layout; a binary of its own so eval_test does not
# link the driver's data library.
navidrive_test(eval_driver_score_test SOURCES driver_score_test.cc
               LIBS navidrive_driver_data navidrive_eval nlohmann_json::nlohmann_json)
# eval-l2 import, and the keyframe protocol, against clips nusc-slice wrote from a nusc-synth dataroot.
navidrive_test(eval_planner_import_test SOURCES planner_import_test.cc keyframe_protocol_test.cc
               LIBS navidrive_eval navidrive_clip navidrive_synth navidrive_shard nlohmann_json::nlohmann_json)
