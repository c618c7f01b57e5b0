# clip: 8 s windows of nuScenes scenes (waypoints, ego state, cameras, agents), the clips shard,
# and the paper's released JSON Lines layout (export and import).
find_package(simdjson REQUIRED)

# The typed clips shard (layout constants, reader, writer) and the token-keyed shards beside it: a
# library of its own on shard alone, so that every stage reading clips links it without pulling in
# the slicer (which links command, which reads clips).
add_library(navidrive_clips_shard STATIC clips_shard.cc predictions_shard.cc row_shards.cc scene_split.cc)
target_include_directories(navidrive_clips_shard PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(navidrive_clips_shard PUBLIC navidrive_shard navidrive_util PRIVATE nlohmann_json::nlohmann_json)

add_library(navidrive_clip STATIC slicer.cc navidrive_jsonl.cc)
target_include_directories(navidrive_clip PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(navidrive_clip PUBLIC navidrive_clips_shard navidrive_nusc navidrive_command navidrive_shard
  PRIVATE simdjson::simdjson)
