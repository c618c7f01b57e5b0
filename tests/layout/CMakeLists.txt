# The source tree's own structure: the domains under lib/ include each other without a cycle.
add_test(NAME layout.DomainsHaveNoIncludeCycle COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/domains_test.sh ${CMAKE_SOURCE_DIR})
navidrive_label_script_tests()
