# One test file per lib/driver unit; driver_fixture / event_file_reader are the shared helpers.
navidrive_test(driver_test
  SOURCES driver_fixture.cc event_file_reader.cc
          tfevents_test.cc tokenizer_test.cc grammar_test.cc consensus_test.cc dataset_test.cc
          model_config_test.cc model_dir_test.cc token_pick_test.cc predictions_writer_test.cc
          train_test.cc predict_test.cc mlp_test.cc distributed_test.cc
          step_bound_test.cc step_bound_predict_test.cc lanes_test.cc ensemble_test.cc decoder_test.cc attention_loops_test.cc
          softmax_rows_test.cc retrain_test.cc
  LIBS navidrive_driver nlohmann_json::nlohmann_json
  TEST_PROPERTIES TIMEOUT 120)

# driver-sft train as 2 local processes (torchrun's variables, 127.0.0.1, a free port) against 1
# process: the loss curve, --resume across world sizes, a killed / hung / missing rank, bad launches.
add_test(NAME driver.Distributed.TwoProcessesMatchOne
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/distributed_train_test.sh ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(driver.Distributed.TwoProcessesMatchOne PROPERTIES TIMEOUT 300 LABELS cluster)

# The layers of lib/driver include only the layers below them (and libtorch only where built with it).
add_test(NAME driver.Layering COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/layering_test.sh ${CMAKE_SOURCE_DIR})

navidrive_label_script_tests()

# The training step's fast path against torch's autograd (includes libtorch, as lib/driver's
# model layer does).
find_package(Torch REQUIRED)
navidrive_test(driver_fast_step_test
  SOURCES fast_step_test.cc
  LIBS navidrive_driver ${TORCH_LIBRARIES}
  TEST_PROPERTIES TIMEOUT 120)
target_include_directories(driver_fast_step_test SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
