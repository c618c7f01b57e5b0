# nusc: nuScenes v1.0 tables, CAN bus expansion, official splits, pose geometry.
find_package(simdjson REQUIRED)
add_library(navidrive_nusc STATIC tables.cc resolve.cc can_bus.cc splits.cc geometry.cc json.cc)
target_include_directories(navidrive_nusc PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
# PUBLIC: nusc/json.h includes simdjson.h, and every translation unit that does must see the same
# SIMDJSON_THREADS_ENABLED (simdjson::simdjson's interface definition), or ondemand::parser has two
# layouts in one program (a parser made in a test and used in json.cc overran its stack slot).
target_link_libraries(navidrive_nusc PUBLIC navidrive_shard simdjson::simdjson)
