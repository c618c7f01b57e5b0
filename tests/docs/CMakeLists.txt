# Every ```sh runnable block of README.md and docs/*.md, run on the nusc-synth fixture with the
# built tools on PATH (runnable_docs_test.sh says how each block runs and checks itself first).
add_test(NAME docs.RunnableBlocks
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/runnable_docs_test.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(docs.RunnableBlocks PROPERTIES LABELS e2e TIMEOUT 600)
