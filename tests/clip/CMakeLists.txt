navidrive_test(clip_plausibility_test SOURCES plausibility_test.cc LIBS navidrive_clips_shard)
navidrive_test(clip_test SOURCES clip_test.cc LIBS navidrive_clip navidrive_release navidrive_command navidrive_synth nlohmann_json::nlohmann_json)
navidrive_test(clips_shard_test SOURCES clips_shard_test.cc LIBS navidrive_clips_shard)
navidrive_test(clip_sample_tokens_test SOURCES sample_tokens_test.cc LIBS navidrive_clip navidrive_synth)
navidrive_test(clip_implausible_slice_test SOURCES implausible_slice_test.cc
               LIBS navidrive_clip navidrive_synth nlohmann_json::nlohmann_json)
navidrive_test(clip_keyframe_protocol_test SOURCES keyframe_protocol_test.cc
               LIBS navidrive_clip navidrive_command navidrive_synth nlohmann_json::nlohmann_json)
