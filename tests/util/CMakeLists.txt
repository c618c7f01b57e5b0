navidrive_test(util_test SOURCES status_test.cc rng_test.cc json_test.cc cli_test.cc file_test.cc path_guard_test.cc output_path_test.cc redact_test.cc interrupt_test.cc LIBS navidrive_util)
