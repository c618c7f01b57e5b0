# clip: 8 s windows of nuScenes scenes (waypoints, ego state, cameras, agents) and the clips shard.
# The paper's released JSON Lines layout, which reads and writes clips, commands, reasons and
# actions, sits above this domain in lib/release.

# The typed clips shard (layout constants, reader, writer), the token-keyed shards beside it and
# the scene split: a library of its own on shard alone, so that every stage reading clips links it
# without pulling in the slicer.
add_library(navidrive_clips_shard STATIC clips_shard.cc plausibility.cc predictions_shard.cc row_shards.cc scene_split.cc)
target_include_directories(navidrive_clips_shard PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(navidrive_clips_shard PUBLIC navidrive_shard navidrive_util PRIVATE nlohmann_json::nlohmann_json)

add_library(navidrive_clip STATIC slicer.cc slice_options.cc sample_tokens.cc slice_report.cc)
target_include_directories(navidrive_clip PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(navidrive_clip PUBLIC navidrive_clips_shard navidrive_nusc navidrive_shard)
