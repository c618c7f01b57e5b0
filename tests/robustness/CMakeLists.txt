# Hostile inputs through the built tools, as a user runs them (NAVIDRIVE_BIN): well-formed values
# that are wrong (NaN, 1e300, zero quaternions, invalid UTF-8) must end in an error that names the
# row or token, never in a shard that looks fine.
navidrive_test(robustness_test SOURCES tool_run.cc value_attacks_test.cc
               LIBS navidrive_synth navidrive_shard nlohmann_json::nlohmann_json)
add_dependencies(robustness_test nusc-slice command-labeler action-fit shard eval-l2 driver-sft navi-gen navi-stage)

# Path attacks (an output that is an input under another spelling, outputs that collide, a manifest
# that is an input or an output) and message attacks (missing inputs, a child's signal, a BOM, kills
# at work) through every tool.
add_test(NAME robustness.Paths.OutputNeverDestroysAnInput
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/path_attacks.sh ${CMAKE_BINARY_DIR}/bin)
add_test(NAME robustness.Messages.NameTheRealCause
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/message_attacks.sh ${CMAKE_BINARY_DIR}/bin)
# Device and link attacks: a device, FIFO, /dev/stdout or symlink as an output is written through,
# never replaced; long names and paths; a FIFO as an input.
add_test(NAME robustness.Paths.DevicesAndLinksAreWrittenThrough
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/device_attacks.sh ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(robustness.Paths.OutputNeverDestroysAnInput robustness.Messages.NameTheRealCause
                     robustness.Paths.DevicesAndLinksAreWrittenThrough PROPERTIES TIMEOUT 300)
navidrive_test(robustness_driver_test SOURCES driver_values_test.cc LIBS navidrive_shard)
add_dependencies(robustness_driver_test driver-sft command-labeler)

# Kill tests: every tool that writes a file or a directory, SIGKILLed at several offsets of one
# measured run (NAVIDRIVE_KILL_OFFSETS, default 4): its output is absent or whole, a rerun cleans up.
navidrive_test(robustness_kill_test SOURCES kill_test.cc file_set_test.cc LIBS navidrive_util TEST_PROPERTIES TIMEOUT 300)
add_dependencies(robustness_kill_test nusc-synth nusc-slice command-labeler navi-gen action-fit driver-sft eval-l2 shard)

# The fuzz corpus through the built tools: mutants of every input kind to every tool that reads it
# (NAVIDRIVE_TOOL_FUZZ_MUTANTS per input and tool, default 6: one of each mutation).
navidrive_test(robustness_tool_fuzz_test SOURCES tool_run.cc tool_fuzz_test.cc LIBS navidrive_synth
               TEST_PROPERTIES TIMEOUT 300)
add_dependencies(robustness_tool_fuzz_test nusc-synth nusc-slice command-labeler navi-gen action-fit driver-sft eval-l2
                 shard)

navidrive_label_script_tests()
