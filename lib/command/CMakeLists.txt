# command: the high-level driving command of each clip (six classes), from the ground-truth
# endpoint as the paper does, or from the past trajectory only (no leak of the answer).
add_library(navidrive_command STATIC command.cc commands_shard.cc labeler.cc)
target_include_directories(navidrive_command PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(navidrive_command PUBLIC navidrive_clips_shard navidrive_shard)
