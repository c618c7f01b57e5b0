#include "release/scene_finder.h"

#include <algorithm>
#include <cstdlib>

namespace navidrive::release {

Result<std::unique_ptr<SceneFinder>> SceneFinder::Open(const std::string& dataroot, const std::string& version,
                                                       int64_t max_gap_us) {
  std::unique_ptr<SceneFinder> f(new SceneFinder());
  nusc::LoadOptions load;
  load.annotations = false;
  NAVI_ASSIGN_OR_RETURN(f->db_, nusc::Database::Load(dataroot, version, load));
  f->max_gap_us_ = max_gap_us;
  for (const nusc::Sample& s : f->db_->samples) {
    if (s.scene >= 0) f->keyframes_.emplace_back(s.timestamp, s.scene);
  }
  if (f->keyframes_.empty()) return Status::InvalidData("{}: no keyframes in {}", dataroot, version);
  std::sort(f->keyframes_.begin(), f->keyframes_.end());
  return f;
}

Result<std::string> SceneFinder::SceneOf(const std::string& token, int64_t cam_front_us) const {
  const int32_t sample = db_->FindSample(token);
  if (sample >= 0 && db_->samples[sample].scene >= 0) return db_->scenes[db_->samples[sample].scene].name;
  if (cam_front_us <= 0) {
    return Status::InvalidData("token {} is not a sample of {} and the record has no CAM_FRONT time", token,
                               db_->dataroot());
  }
  auto it = std::lower_bound(keyframes_.begin(), keyframes_.end(), std::pair<int64_t, int32_t>(cam_front_us, -1));
  auto best = keyframes_.end();
  for (auto c : {it, it == keyframes_.begin() ? keyframes_.end() : std::prev(it)}) {
    if (c == keyframes_.end()) continue;
    if (best == keyframes_.end() || std::llabs(c->first - cam_front_us) < std::llabs(best->first - cam_front_us)) best = c;
  }
  const int64_t gap = std::llabs(best->first - cam_front_us);
  if (gap > max_gap_us_) {
    return Status::InvalidData("no keyframe of {} within {} ms of its CAM_FRONT time {} (nearest {:.1f} ms away)",
                               db_->dataroot(), max_gap_us_ / 1000, cam_front_us, gap / 1000.0);
  }
  return db_->scenes[best->second].name;
}

}  // namespace navidrive::release
