# release: the paper's released JSON Lines records (TAMU-CVRL/NaviDrive data/*.jsonl), imported
# into and exported from our shards. Above clip, command and action: a record holds all four kinds.
find_package(simdjson REQUIRED)
add_library(navidrive_release STATIC navidrive_jsonl.cc parse_record.cc import.cc scene_finder.cc slice.cc)
target_include_directories(navidrive_release PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(navidrive_release PUBLIC navidrive_clip navidrive_clips_shard navidrive_command navidrive_shard
  PRIVATE simdjson::simdjson)
