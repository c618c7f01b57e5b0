# driver: the Driver model of NaviDriveVLM, in layers, each a target that links only the ones below
# it (tests/driver/layering_test.sh checks the includes follow):
#   data/     torch-free: examples from shards, the tokenizer, the output grammar, model config
#   kernels/  torch-free: the decoder's hand-written loops (attention, softmax, CPU products)
#   options   torch-free: options.h, the plain types driver-sft's flags bind to
#   model/    torch: the modules, batches, the loss, checkpoints, the model directory
#   train/    torch: the trainer, its schedule, the collective (data-parallel) layer, metrics logs
#   sample/   torch: the KV-cached constrained sampler, token picks, consensus, predictions shard
#   top       driver.h's entry points (train.cc, predict.cc) and the model kinds (lm.cc, mlp.cc)
# libtorch is the only heavy dependency (each torch translation unit costs ~30 s to compile) and
# stays out of data, kernels and options, so the tools and tests that need only those skip it.
find_package(Torch REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgcodecs imgproc)

set(DRIVER_DIR ${CMAKE_CURRENT_SOURCE_DIR})
function(navidrive_driver_layer name)
  cmake_parse_arguments(L "TORCH" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  list(TRANSFORM L_SOURCES PREPEND ${DRIVER_DIR}/)
  add_library(${name} STATIC ${L_SOURCES})
  target_include_directories(${name} PUBLIC ${DRIVER_DIR}/..)
  target_link_libraries(${name} PUBLIC ${L_PUBLIC} PRIVATE ${L_PRIVATE} nlohmann_json::nlohmann_json)
  if(L_TORCH)
    target_include_directories(${name} SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})
    target_link_libraries(${name} PRIVATE ${TORCH_LIBRARIES} ${OpenCV_LIBS} ${CMAKE_DL_LIBS})
  endif()
endfunction()

navidrive_driver_layer(navidrive_driver_data
  SOURCES data/dataset.cc data/tokenizer.cc data/encode.cc data/grammar.cc data/model_config.cc data/score.cc
  PUBLIC navidrive_clips_shard navidrive_shard navidrive_action navidrive_command navidrive_eval)
navidrive_driver_layer(navidrive_driver_kernels
  SOURCES kernels/attention_loops.cc kernels/softmax_rows.cc kernels/cpu_gemm.cc kernels/train_attention.cc
  PUBLIC navidrive_util
  PRIVATE PkgConfig::SLEEF ${CMAKE_DL_LIBS})
navidrive_driver_layer(navidrive_driver_options
  SOURCES options.cc summary_json.cc
  PUBLIC navidrive_driver_data)
navidrive_driver_layer(navidrive_driver_model TORCH
  SOURCES model/model.cc model/checkpoint.cc model/batch.cc model/lm_loss.cc model/runtime.cc model/model_dir.cc
          model/fast_step.cc
  PUBLIC navidrive_driver_options navidrive_driver_kernels)
navidrive_driver_layer(navidrive_driver_train TORCH
  SOURCES train/lm_train.cc train/schedule.cc train/collective_launch.cc train/collective.cc
          train/metrics_log.cc train/tfevents.cc
  PUBLIC navidrive_driver_model
  PRIVATE PkgConfig::ISAL)
navidrive_driver_layer(navidrive_driver_sample TORCH
  SOURCES sample/lm_predict.cc sample/sampler.cc sample/shared_step.cc sample/token_pick.cc
          sample/candidates.cc sample/consensus.cc sample/predictions_writer.cc
  PUBLIC navidrive_driver_model)
navidrive_driver_layer(navidrive_driver TORCH
  SOURCES train.cc predict.cc driver_model.cc lm.cc mlp.cc
  PUBLIC navidrive_driver_train navidrive_driver_sample)

# Data-parallel training over c10d (collective.cc): libtorch exports ProcessGroupGloo, whose
# header is behind USE_C10D_GLOO and includes Gloo's own (libgloo-dev). A CUDA libtorch also
# takes NCCL for CUDA tensors.
set_source_files_properties(${DRIVER_DIR}/train/collective.cc PROPERTIES COMPILE_DEFINITIONS USE_C10D_GLOO)
if(TORCH_CUDA_LIBRARIES AND EXISTS "${TORCH_INSTALL_PREFIX}/include/torch/csrc/distributed/c10d/ProcessGroupNCCL.hpp")
  set_property(SOURCE ${DRIVER_DIR}/train/collective.cc APPEND PROPERTY COMPILE_DEFINITIONS USE_C10D_NCCL)
endif()
