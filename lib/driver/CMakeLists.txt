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
  ${CMAKE_CURRENT_SOURCE_DIR}/tfevents.cc)
target_include_directories(navidrive_driver_data PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(navidrive_driver_data PUBLIC navidrive_clips_shard navidrive_shard navidrive_action navidrive_command
  PRIVATE nlohmann_json::nlohmann_json PkgConfig::ISAL)

# The two torch translation units (each costs ~30 s to compile): model + checkpoint, and the
# train / predict loops.
add_library(navidrive_driver STATIC
  ${CMAKE_CURRENT_SOURCE_DIR}/model.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/run.cc)
target_include_directories(navidrive_driver PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_include_directories(navidrive_driver SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})
target_link_libraries(navidrive_driver PUBLIC navidrive_driver_data
  PRIVATE ${TORCH_LIBRARIES} ${OpenCV_LIBS} nlohmann_json::nlohmann_json)
