# Hostile inputs through the built tools, as a user runs them (NAVIDRIVE_BIN): well-formed values
# that are wrong (NaN, 1e300, zero quaternions, invalid UTF-8) must end in an error that names the
# row or token, never in a shard that looks fine.
navidrive_test(robustness_test SOURCES tool_run.cc value_attacks_test.cc
               LIBS navidrive_synth navidrive_shard nlohmann_json::nlohmann_json)
add_dependencies(robustness_test nusc-slice command-labeler action-fit shard)
