# Helpers shared by several test suites (and the navi benchmark); no GoogleTest in here.
add_library(navidrive_test_common STATIC clips_shard.cc json_files.cc)
target_include_directories(navidrive_test_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)  # "common/..."
target_link_libraries(navidrive_test_common PUBLIC navidrive_shard nlohmann_json::nlohmann_json)
