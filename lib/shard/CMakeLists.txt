# shard: Arrow IPC files (Feather V2), written from the format specification.
set(NAVIDRIVE_SHARD_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/types.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/array.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/builder.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/compression.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/fb_schema.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/format.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/writer.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/layouts.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/batch_decoder.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/reader.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/metadata.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/declared.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/inspect.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/concat.cc
  ${NAVIDRIVE_GEN_DIR}/declared_schemas_data.cc)
# The fuzz test recompiles these with sanitizers.
set(NAVIDRIVE_SHARD_SOURCES ${NAVIDRIVE_SHARD_SOURCES} CACHE INTERNAL "")
find_package(simdjson REQUIRED)
add_library(navidrive_shard STATIC ${NAVIDRIVE_SHARD_SOURCES})
add_dependencies(navidrive_shard navidrive_arrow_fbs)
target_include_directories(navidrive_shard PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/.. PRIVATE ${NAVIDRIVE_GEN_DIR})
target_link_libraries(navidrive_shard PUBLIC navidrive_util
  PRIVATE flatbuffers::flatbuffers_shared zstd::libzstd_shared PkgConfig::LZ4 nlohmann_json::nlohmann_json
          simdjson::simdjson)
