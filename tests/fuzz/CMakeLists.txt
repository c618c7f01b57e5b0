# The shard reader under AddressSanitizer + UndefinedBehaviorSanitizer: lib/util and lib/shard are
# compiled again, instrumented, into this one test binary, so the rest of the build stays fast.
find_package(simdjson REQUIRED)
file(GLOB UTIL_SOURCES ${CMAKE_SOURCE_DIR}/lib/util/*.cc)
set(SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
# kind_fuzz_test.cc puts every shard kind through every typed reader: the token-keyed readers of
# lib/clip and eval's loaders (torch-free, so they fit in here) are compiled in too.
set(KIND_READER_SOURCES
  ${CMAKE_SOURCE_DIR}/lib/clip/clips_shard.cc ${CMAKE_SOURCE_DIR}/lib/clip/predictions_shard.cc
  ${CMAKE_SOURCE_DIR}/lib/clip/row_shards.cc ${CMAKE_SOURCE_DIR}/lib/clip/plausibility.cc
  ${CMAKE_SOURCE_DIR}/lib/eval/inputs.cc
  ${CMAKE_SOURCE_DIR}/lib/eval/metrics.cc ${CMAKE_SOURCE_DIR}/lib/eval/collision.cc
  ${CMAKE_SOURCE_DIR}/tests/common/clips_shard.cc)
add_executable(shard_fuzz_test shard_fuzz_test.cc kind_fuzz_test.cc ${NAVIDRIVE_SHARD_SOURCES} ${UTIL_SOURCES}
               ${KIND_READER_SOURCES})
add_dependencies(shard_fuzz_test navidrive_arrow_fbs)
target_compile_options(shard_fuzz_test PRIVATE ${SANITIZE} -O1 -g)
target_link_options(shard_fuzz_test PRIVATE ${SANITIZE})
target_include_directories(shard_fuzz_test PRIVATE ${CMAKE_SOURCE_DIR}/lib ${CMAKE_SOURCE_DIR}/tests/shard
                                                   ${CMAKE_SOURCE_DIR}/tests
                                                   ${NAVIDRIVE_GEN_DIR} ${CLI11_INCLUDE_DIR})
target_compile_definitions(shard_fuzz_test PRIVATE NAVIDRIVE_VERSION_STRING="${PROJECT_VERSION}")
target_link_libraries(shard_fuzz_test PRIVATE GTest::gtest GTest::gtest_main fmt::fmt PkgConfig::XXHASH
  flatbuffers::flatbuffers_shared zstd::libzstd_shared PkgConfig::LZ4 nlohmann_json::nlohmann_json simdjson::simdjson)
get_filename_component(domain ${CMAKE_CURRENT_SOURCE_DIR} NAME)
gtest_discover_tests(shard_fuzz_test TEST_PREFIX "${domain}." WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                     DISCOVERY_TIMEOUT 60
                     PROPERTIES ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1" TIMEOUT 600 LABELS fuzz)
