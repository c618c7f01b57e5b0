find_package(GTest REQUIRED)
include(GoogleTest)

# Tests run with the checkout root as working directory, so ../shared/data resolves next to the
# checkout as it does for a user running them by hand. Tests that need it skip with a message
# when it is absent.
set(NAVIDRIVE_TEST_WORKDIR ${CMAKE_SOURCE_DIR})

# navidrive_test(<name> SOURCES ... LIBS ... [TEST_PROPERTIES ...]): one GoogleTest binary in tests/<domain>/; each TEST
# becomes a ctest test named <domain>.Suite.Case. Every test links tests/common (shared helpers such as
# the clips shard builder, included as "common/...").
function(navidrive_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;TEST_PROPERTIES" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} navidrive_test_common GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE NAVIDRIVE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                             NAVIDRIVE_BINARY_DIR="${CMAKE_BINARY_DIR}")
  get_filename_component(domain ${CMAKE_CURRENT_SOURCE_DIR} NAME)
  gtest_discover_tests(${name} TEST_PREFIX "${domain}." WORKING_DIRECTORY ${NAVIDRIVE_TEST_WORKDIR} DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "NAVIDRIVE_BIN=${CMAKE_BINARY_DIR}/bin" ${T_TEST_PROPERTIES})
endfunction()

navidrive_add_subdirs(${CMAKE_CURRENT_SOURCE_DIR})
