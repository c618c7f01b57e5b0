# Arrow IPC interoperability with the apache-arrow and nodejs-polars npm packages on Node.js: the
# setup test installs the pinned packages (package-lock.json) into the build tree; the C++ tests
# and polars_test.sh then run the scripts.
find_program(NODE_EXECUTABLE node REQUIRED)
find_program(NPM_EXECUTABLE npm REQUIRED)
set(INTEROP_DIR ${CMAKE_BINARY_DIR}/interop)
foreach(f package.json package-lock.json codecs.js read_ours.js write_js.js polars_roundtrip.js)
  configure_file(${f} ${INTEROP_DIR}/${f} COPYONLY)
endforeach()

add_test(NAME interop.NpmInstall
         COMMAND ${NPM_EXECUTABLE} ci --no-audit --no-fund --loglevel=error
         WORKING_DIRECTORY ${INTEROP_DIR})
set_tests_properties(interop.NpmInstall PROPERTIES FIXTURES_SETUP interop_npm TIMEOUT 300)

find_package(nlohmann_json REQUIRED)
navidrive_test(interop_test SOURCES interop_test.cc LIBS navidrive_shard nlohmann_json::nlohmann_json
               TEST_PROPERTIES FIXTURES_REQUIRED interop_npm)
target_include_directories(interop_test PRIVATE ${CMAKE_SOURCE_DIR}/tests/shard)
target_compile_definitions(interop_test PRIVATE NAVIDRIVE_NODE="${NODE_EXECUTABLE}"
                                                NAVIDRIVE_INTEROP_DIR="${INTEROP_DIR}")

# Every shard kind the pipeline writes, made by the tools: polars reads ours, and our reader and the
# tools that consume each kind read what polars' writeIPC writes (Utf8View, LargeList, dictionaries;
# uncompressed, ZSTD, LZ4) with the same values and outputs.
add_test(NAME interop.Polars.EveryShardKindBothWays
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/polars_test.sh ${CMAKE_BINARY_DIR}/bin ${INTEROP_DIR})
set_tests_properties(interop.Polars.EveryShardKindBothWays PROPERTIES FIXTURES_REQUIRED interop_npm TIMEOUT 300)

navidrive_label_script_tests()
