# pipeline: content-addressed stage runs (manifests) for the make DAGs.
find_package(nlohmann_json REQUIRED)
add_library(navidrive_pipeline STATIC stage.cc stage_lock.cc)
target_include_directories(navidrive_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(navidrive_pipeline PUBLIC navidrive_util PRIVATE nlohmann_json::nlohmann_json)
