#include "synth/traffic_lights.h"

#include <fmt/format.h>

namespace navidrive::synth {

bool IsTrafficLightScene(uint64_t seed, int index, double share) {
  if (share <= 0) return false;
  const uint64_t h = Rng::Mix(seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(index) + 0x5157);
  return static_cast<double>(h >> 11) * 0x1.0p-53 < share;
}

void AppendTrafficLightRows(const Scenario& sc, const std::string& scene_name,
                            const std::vector<std::string>& sample_tokens, const std::vector<double>& keyframe_t_s,
                            std::string* csv) {
  const TrafficLight& l = sc.light;
  for (size_t k = 0; k < keyframe_t_s.size(); ++k) {
    const double t = keyframe_t_s[k];
    fmt::format_to(std::back_inserter(*csv), "{},{},{},{:.2f},{:.2f},{},{}\n", sample_tokens[k], scene_name,
                   l.RedAt(t) ? "red" : "green", l.s_m - EgoArcAt(sc, t), EgoAt(sc, t).speed_mps,
                   l.red && t >= l.brake_t_s ? 1 : 0, l.red ? 1 : 0);
  }
}

}  // namespace navidrive::synth
