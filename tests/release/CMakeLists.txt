navidrive_test(release_test SOURCES import_test.cc
               LIBS navidrive_release navidrive_command navidrive_clips_shard nlohmann_json::nlohmann_json)
