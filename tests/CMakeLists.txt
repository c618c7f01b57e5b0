find_package(GTest REQUIRED)
include(GoogleTest)

# Tests run with the checkout root as working directory, so ../shared/data resolves next to the
# checkout as it does for a user running them by hand. Tests that need it skip with a message
# when it is absent.
set(NAVIDRIVE_TEST_WORKDIR ${CMAKE_SOURCE_DIR})

# Test tiers, as ctest labels (ctest -L <tier>):
#   unit     one part of lib against inputs written for it, seconds each (scripts/test.sh --quick)
#   e2e      the tools, make DAGs, real-data runs and other writers' readers, end to end
#   cluster  Slurm and the data-parallel launches (local daemons, several processes)
#   fuzz     the shard readers under random and truncated input
# A test's tier is its folder's unless it says otherwise (a LABELS property of its own).
function(navidrive_tier_of domain out)
  if(domain MATCHES "^(fuzz|cluster)$")
    set(tier ${domain})
  elseif(domain MATCHES "^(pipeline|robustness|interop|docs)$")
    set(tier e2e)
  else()
    set(tier unit)
  endif()
  set(${out} ${tier} PARENT_SCOPE)
endfunction()

# navidrive_test(<name> SOURCES ... LIBS ... [LABEL tier] [TEST_PROPERTIES ...]): one GoogleTest binary in
# tests/<domain>/; each TEST becomes a ctest test named <domain>.Suite.Case, in the folder's tier unless LABEL
# says otherwise. Every test links tests/common (shared helpers such as the clips shard builder, included as
# "common/...").
function(navidrive_test name)
  cmake_parse_arguments(T "" "LABEL" "SOURCES;LIBS;TEST_PROPERTIES" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} navidrive_test_common GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE NAVIDRIVE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                             NAVIDRIVE_BINARY_DIR="${CMAKE_BINARY_DIR}")
  get_filename_component(domain ${CMAKE_CURRENT_SOURCE_DIR} NAME)
  if(T_LABEL)
    set(tier ${T_LABEL})
  else()
    navidrive_tier_of(${domain} tier)
  endif()
  gtest_discover_tests(${name} TEST_PREFIX "${domain}." WORKING_DIRECTORY ${NAVIDRIVE_TEST_WORKDIR} DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "NAVIDRIVE_BIN=${CMAKE_BINARY_DIR}/bin" LABELS ${tier} ${T_TEST_PROPERTIES})
endfunction()

# Called at the end of a folder's CMakeLists.txt that has script tests (add_test): those without a
# tier of their own take the folder's (set_tests_properties reaches only the folder's own tests).
function(navidrive_label_script_tests)
  get_filename_component(domain ${CMAKE_CURRENT_SOURCE_DIR} NAME)
  navidrive_tier_of(${domain} tier)
  get_property(script_tests DIRECTORY PROPERTY TESTS)
  foreach(t ${script_tests})
    get_test_property(${t} LABELS labels)
    if(NOT labels)
      set_tests_properties(${t} PROPERTIES LABELS ${tier})
    endif()
  endforeach()
endfunction()

navidrive_add_subdirs(${CMAKE_CURRENT_SOURCE_DIR})
