# util: status, logging, progress, hashing, files, cli.
add_library(navidrive_util STATIC status.cc logging.cc progress.cc file.cc output_path.cc redact.cc interrupt.cc hash.cc cli.cc version.cc json.cc)
target_include_directories(navidrive_util PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/.. ${CLI11_INCLUDE_DIR})
target_compile_definitions(navidrive_util PRIVATE NAVIDRIVE_VERSION_STRING="${PROJECT_VERSION}")
target_link_libraries(navidrive_util PUBLIC fmt::fmt nlohmann_json::nlohmann_json PRIVATE PkgConfig::XXHASH)
