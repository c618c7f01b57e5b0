# driver: the Driver model of NaviDriveVLM — dataset assembly from shards, byte-level BPE
# tokenizer, output grammar, and (the only place in navidrive that includes libtorch) the
# transformer / ego-MLP, trainer and KV-cached constrained sampler.
find_package(Torch REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgcodecs imgproc)

# Torch-free part: what the tool, tests and pipelines link without paying for torch headers.
add_library(navidrive_driver_data STATIC
  ${CMAKE_CURRENT_SOURCE_DIR}/dataset.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/tokenizer.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/grammar.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/score.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/consensus.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/tfevents.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/model_config.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/options.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/distributed.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/model_dir.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/encode.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/metrics_log.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/token_pick.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/candidates.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/predictions_writer.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/attention_loops.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/softmax_rows.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/cpu_gemm.cc)
target_include_directories(navidrive_driver_data PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(navidrive_driver_data PUBLIC navidrive_clips_shard navidrive_shard navidrive_action navidrive_command navidrive_eval
  PRIVATE nlohmann_json::nlohmann_json PkgConfig::ISAL PkgConfig::SLEEF)

# The torch part (each torch translation unit costs ~30 s to compile): the modules, checkpoints,
# batches, the trainers, the sampler and the benchmarks. train.cc, predict.cc, lm.cc and
# driver_model.cc are torch-free: what every model kind shares, and the kind registry.
add_library(navidrive_driver STATIC
  ${CMAKE_CURRENT_SOURCE_DIR}/model.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/checkpoint.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/runtime.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/collective.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/batch.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/lm_loss.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/schedule.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/lm_train.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/sampler.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/shared_step.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/lm_predict.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/mlp.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/bench.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/lm.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/driver_model.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/train.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/predict.cc)
target_include_directories(navidrive_driver PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_include_directories(navidrive_driver SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})
target_link_libraries(navidrive_driver PUBLIC navidrive_driver_data
  PRIVATE ${TORCH_LIBRARIES} ${OpenCV_LIBS} nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})

# Data-parallel training over c10d (collective.cc): libtorch exports ProcessGroupGloo, whose
# header is behind USE_C10D_GLOO and includes Gloo's own (libgloo-dev). A CUDA libtorch also
# takes NCCL for CUDA tensors.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/collective.cc PROPERTIES COMPILE_DEFINITIONS USE_C10D_GLOO)
if(TORCH_CUDA_LIBRARIES AND EXISTS "${TORCH_INSTALL_PREFIX}/include/torch/csrc/distributed/c10d/ProcessGroupNCCL.hpp")
  set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/collective.cc APPEND PROPERTY COMPILE_DEFINITIONS USE_C10D_NCCL)
endif()
