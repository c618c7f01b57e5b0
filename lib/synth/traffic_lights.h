// nusc-synth --traffic-lights: which scenes approach a traffic light, and the traffic_lights.csv
// rows that say, per keyframe, what the light is and where (the event list of
// pipelines/traffic_lights.mk).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "synth/scenario.h"

namespace navidrive::synth {

inline constexpr const char* kTrafficLightsCsvHeader = "sample_token,scene,light,distance_m,speed_mps,braking,turns_red\n";

// A pure function of (seed, scene index), drawn apart from the scene's own random stream, so
// that at share 0 every scene is what it was and at any share the other scenes are unchanged.
bool IsTrafficLightScene(uint64_t seed, int index, double share);

// One row per keyframe of a kTrafficLight scene: the light's colour at that keyframe, its distance
// ahead along the ego's path (negative once passed), the ego's speed, 1 once a red light's braking
// has begun, and 1 in a scene whose light turns red (green at first, red from its red_t_s).
void AppendTrafficLightRows(const Scenario& sc, const std::string& scene_name,
                            const std::vector<std::string>& sample_tokens, const std::vector<double>& keyframe_t_s,
                            std::string* csv);

}  // namespace navidrive::synth
