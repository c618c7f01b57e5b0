find_package(nlohmann_json REQUIRED)
navidrive_test(pipeline_test SOURCES stage_test.cc real_data_test.cc LIBS navidrive_pipeline nlohmann_json::nlohmann_json)

# End to end: reproducibility, sharding, incrementality of the make DAG on the nusc-synth fixture.
add_test(NAME pipeline.Dag.ReproducibleShardedIncremental
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/dag_test.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin none)
set_tests_properties(pipeline.Dag.ReproducibleShardedIncremental PROPERTIES TIMEOUT 900)

# pipelines/ablations.mk on a small nusc-synth dataroot (+ a few released records when
# ../shared/data is present): completes, a second make runs nothing, one variant's flags rerun
# only that variant, the report and the table.
add_test(NAME pipeline.Ablations.SharedUpstreamIncremental
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/ablations_test.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(pipeline.Ablations.SharedUpstreamIncremental PROPERTIES TIMEOUT 300)

# The make DAGs reject an unknown NAVIGATOR / DRIVER / ACTION_MODE / EGO_STATE by name before any
# stage runs (make -n only: fast, needs no binaries).
add_test(NAME pipeline.Make.RejectsUnknownChoicesByName
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/choices_test.sh ${CMAKE_SOURCE_DIR})
set_tests_properties(pipeline.Make.RejectsUnknownChoicesByName PROPERTIES TIMEOUT 60)

# Same outputs, byte for byte: the fixture DAG (tiny Driver) and the shared-data recipes against the
# hashes recorded before the code was restructured (tests/pipeline/same_outputs.sha256; re-record
# with --record only for a change that is meant to change outputs, and say which in its commit).
add_test(NAME pipeline.SameOutputs.MatchRecorded
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/same_outputs.sh --golden ${CMAKE_CURRENT_SOURCE_DIR}/same_outputs.sha256
                 ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(pipeline.SameOutputs.MatchRecorded PROPERTIES TIMEOUT 900)

navidrive_label_script_tests()
