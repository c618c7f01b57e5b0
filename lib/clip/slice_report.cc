#include "clip/slice_report.h"

#include <fmt/core.h>
#include <fmt/ranges.h>

#include "clip/clips_layout.h"
#include "util/json.h"
#include "util/logging.h"

namespace navidrive::clip {

std::string SliceParamsJson(const SliceOptions& o) {
  const char* mode = o.ego_state == EgoStateMode::kAuto ? "auto" : o.ego_state == EgoStateMode::kCanBus ? "can_bus" : "ego_pose";
  const Json params = {{"version", o.version},
                       {"split", o.split},
                       {"scenes", o.scenes},
                       {"ego_state", mode},
                       {"max_can_gap_s", o.max_can_gap_s},
                       {"exclude_can_blacklist", o.exclude_can_blacklist},
                       {"agents", o.agents},
                       {"agent_radius_m", o.agent_radius_m},
                       {"min_visibility", o.min_visibility},
                       {"max_heading_step_rad", o.max_heading_step_rad},
                       {"drop_heading_jumps", o.drop_heading_jumps},
                       {"num_past", kNumPast},
                       {"num_future", kNumFuture}};
  // Only when given or changed: the default params stay as they were.
  const PlausibilityBounds defaults;
  const bool bounds_changed = o.plausible.max_speed_mps != defaults.max_speed_mps ||
                              o.plausible.max_accel_mps2 != defaults.max_accel_mps2 ||
                              o.plausible.max_step_m != defaults.max_step_m;
  const bool keyframes = o.protocol == SliceProtocol::kKeyframe;
  if (o.sample_tokens_path.empty() && !bounds_changed && !keyframes) return DumpSpaced(params);
  Json more = params;
  if (keyframes) {
    more["protocol"] = "keyframe";
    more["num_future"] = kKeyframeHorizon;
  }
  if (!o.sample_tokens_path.empty()) more["sample_tokens"] = o.sample_tokens_path;
  if (bounds_changed) {
    more["plausible"] = {{"max_speed_mps", o.plausible.max_speed_mps},
                         {"max_accel_mps2", o.plausible.max_accel_mps2},
                         {"max_step_m", o.plausible.max_step_m}};
  }
  return DumpSpaced(more);
}

void LogSliceSummary(const SliceOptions& o, const SliceStats& stats) {
  log::Info("{} clips from {} scenes -> {} (ego state: {} can_bus, {} ego_pose{}); skipped scenes: {} shorter than {} "
            "keyframes, {} CAN-blacklisted, {} not in the dataroot; {} agent boxes{}{}",
            stats.windows, stats.scenes_used, o.out_path, stats.windows_can_bus, stats.windows_ego_pose,
            stats.can_gap_fallbacks ? fmt::format(", {} for lack of a CAN message within {} s", stats.can_gap_fallbacks,
                                                  o.max_can_gap_s)
                                    : "",
            stats.scenes_too_short, o.protocol == SliceProtocol::kKeyframe ? 1 : kWindow, stats.scenes_blacklisted,
            stats.scenes_missing, stats.agents,
            stats.windows_heading_jump
                ? fmt::format("; {} windows span a heading jump ({} left out)", stats.windows_heading_jump, stats.windows_dropped)
                : "",
            o.sample_tokens_path.empty()
                ? ""
                : fmt::format("; {} windows not in {}", stats.windows_not_listed, o.sample_tokens_path));
  if (stats.windows_implausible > 0) {
    log::Warn("{} windows left out: an ego state or a waypoint step past the plausible bounds (|speed| {} m/s, "
              "|acceleration| {} m/s^2, a 0.5 s step {} m), e.g. {}",
              stats.windows_implausible, o.plausible.max_speed_mps, o.plausible.max_accel_mps2, o.plausible.max_step_m,
              fmt::join(stats.implausible_examples, "; "));
  }
  if (o.protocol == SliceProtocol::kKeyframe) {
    log::Info("keyframe protocol: {} samples, {} of them with less than {} s of future (a scene's last {} keyframes: "
              "eval-l2 scores only the others, as VAD and ST-P3 do); {} samples left out without an ego state (no "
              "CAN message, fewer than 2 past keyframes)",
              stats.windows, stats.windows_short_future, kKeyframeHorizon / 2, kKeyframeHorizon,
              stats.windows_no_ego_state);
  }
}

}  // namespace navidrive::clip
