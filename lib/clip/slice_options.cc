// nusc-slice's options: parsing the enumerations and checking the values before any table is read.
#include <algorithm>

#include "clip/slicer.h"
#include "nusc/splits.h"

namespace navidrive::clip {

Result<EgoStateMode> ParseEgoStateMode(std::string_view text) {
  if (text == "auto") return EgoStateMode::kAuto;
  if (text == "can_bus") return EgoStateMode::kCanBus;
  if (text == "ego_pose") return EgoStateMode::kEgoPose;
  return Status::InvalidArgument("--ego-state '{}': expected auto, can_bus or ego_pose", text);
}

Result<SliceProtocol> ParseSliceProtocol(std::string_view text) {
  if (text == "window") return SliceProtocol::kWindow;
  if (text == "keyframe") return SliceProtocol::kKeyframe;
  return Status::InvalidArgument("--protocol '{}': expected window or keyframe", text);
}

Status SliceOptions::Check() const {
  if (dataroot.empty()) return Status::InvalidArgument("--dataroot is required");
  if (version.empty()) return Status::InvalidArgument("--version is required");
  if (out_path.empty()) return Status::InvalidArgument("--out is required");
  if (!split.empty() && !scenes.empty()) return Status::InvalidArgument("give --split or --scenes, not both");
  if (!split.empty() && std::find(nusc::SplitNames().begin(), nusc::SplitNames().end(), split) == nusc::SplitNames().end()) {
    return Status::InvalidArgument("--split must be one of train, val, mini_train, mini_val");
  }
  if (!(max_can_gap_s > 0)) return Status::InvalidArgument("--max-can-gap-s must be > 0");
  if (!(agent_radius_m > 0)) return Status::InvalidArgument("--agent-radius-m must be > 0");
  if (min_visibility < 0 || min_visibility > 4) return Status::InvalidArgument("--min-visibility must be 0..4");
  if (!(max_heading_step_rad >= 0)) return Status::InvalidArgument("--max-heading-step must be >= 0 (0: no check)");
  return plausible.Check();
}

}  // namespace navidrive::clip
