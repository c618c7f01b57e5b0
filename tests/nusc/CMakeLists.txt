navidrive_test(nusc_test SOURCES nusc_test.cc LIBS navidrive_nusc navidrive_clip navidrive_release nlohmann_json::nlohmann_json)
navidrive_test(nusc_json_test SOURCES json_test.cc LIBS navidrive_nusc)
