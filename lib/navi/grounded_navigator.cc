// --backend grounded: RunGrounded (navi/grounded.h) on every clip.
#include <cmath>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "navi/grounded.h"
#include "navi/internal/navigators.h"
#include "util/logging.h"
#include "util/progress.h"

namespace navidrive::navi::internal {
namespace {

class GroundedNavigator final : public Navigator {
 public:
  GroundedNavigator(GroundedOptions options, std::string clips_path)
      : options_(options), clips_path_(std::move(clips_path)) {}

  Result<std::vector<NaviRow>> Generate(const std::vector<ClipInput>& clips, NaviGenStats*) override {
    std::vector<NaviRow> rows(clips.size());
    int64_t without_agents = 0;
    Progress progress("grounded reasoning", static_cast<int64_t>(clips.size()), "clips");
    int64_t not_finite = 0;
    for (size_t i = 0; i < clips.size(); ++i) {
      const ClipInput& c = clips[i];
      // A text from a NaN speed ("driving at nan m/s") is no reasoning: the row says why instead.
      if (!std::isfinite(c.speed_mps) || !std::isfinite(c.accel_mps2[0]) || !std::isfinite(c.yaw_rate_rps)) {
        rows[i].error = fmt::format("ego state not finite (speed {}, acceleration {}, yaw rate {})", c.speed_mps,
                                    c.accel_mps2[0], c.yaw_rate_rps);
        rows[i].samples.emplace_back(std::nullopt);
        if (not_finite++ < 5) log::Warn("{}: row {} (token {}): {}", clips_path_, c.row, c.token, rows[i].error);
        progress.Add(1);
        continue;
      }
      const GroundedReply g = RunGrounded(c, options_);
      rows[i].SetReply(g.text);
      rows[i].samples.emplace_back(g.text);
      without_agents += clips[i].has_agents ? 0 : 1;
      progress.Add(1);
    }
    progress.Finish();
    if (not_finite > 0) log::Warn("{}: {} of {} clips have no finite ego state: no reasoning for them", clips_path_, not_finite, clips.size());
    if (without_agents > 0) {
      log::Warn("{}: {} of {} clips have no agents column (slice with annotations for a grounded Perception)",
                clips_path_, without_agents, clips.size());
    }
    return rows;
  }

  void AddParams(nlohmann::json* params) const override {
    const GroundedOptions& g = options_;
    (*params)["grounded"] = {{"max_agents", g.max_agents},
                             {"moving_speed_mps", g.moving_speed_mps},
                             {"lane_half_width_m", g.lane_half_width_m},
                             {"lead_range_m", g.lead_range_m},
                             {"stop_gap_m", g.stop_gap_m},
                             {"pedestrian_range_m", g.pedestrian_range_m},
                             {"pedestrian_stop_m", g.pedestrian_stop_m}};
  }

 private:
  GroundedOptions options_;
  std::string clips_path_;
};

}  // namespace

Status CheckGroundedOptions(const NaviGenOptions&) { return Status::Ok(); }

Result<std::unique_ptr<Navigator>> CreateGroundedNavigator(const NaviGenOptions& options) {
  return std::unique_ptr<Navigator>(std::make_unique<GroundedNavigator>(options.grounded, options.clips_path));
}

}  // namespace navidrive::navi::internal
