#include "nusc/can_bus.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "nusc/json.h"

namespace navidrive::nusc {

std::string CanPosePath(const std::string& dataroot, const std::string& scene_name) {
  return dataroot + "/can_bus/" + scene_name + "_pose.json";
}

Result<std::vector<CanPose>> LoadCanPoses(const std::string& dataroot, const std::string& scene_name) {
  const std::string path = CanPosePath(dataroot, scene_name);
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return Status::NotFound("{}: no CAN bus pose file", path);
  NAVI_ASSIGN_OR_RETURN(simdjson::padded_string text, json::LoadFile(path));
  // One parser per thread for all the scenes' files: its buffers are allocated once.
  thread_local simdjson::ondemand::parser parser;
  std::vector<CanPose> out;
  out.reserve(text.size() / 200);  // a message is ~290 bytes of JSON
  NAVI_RETURN_IF_ERROR(json::ForEachObject(path, text, &parser, [&](int64_t row, json::Object& o) -> Status {
    CanPose m;
    bool has_utime = false;
    for (auto field_result : o) {
      simdjson::ondemand::field field;
      json::Where w{&path, row, {}, {}};
      if (auto e = std::move(field_result).get(field)) return json::ErrorAt(w, e);
      // Keys compared unescaped (every CAN bus key is plain ASCII).
      const simdjson::ondemand::raw_json_string key = field.key();
      json::Value& v = field.value();
      auto is = [&](const char* name) {
        if (!key.unsafe_is_equal(name)) return false;
        w.field = name;
        return true;
      };
      if (is("utime")) {
        has_utime = true;
        NAVI_RETURN_IF_ERROR(json::GetInt64(v, w, &m.utime));
      } else if (is("pos")) {
        NAVI_RETURN_IF_ERROR(json::GetDoubles(v, w, m.pos.data(), 3));
      } else if (is("vel")) {
        NAVI_RETURN_IF_ERROR(json::GetDoubles(v, w, m.vel.data(), 3));
      } else if (is("accel")) {
        NAVI_RETURN_IF_ERROR(json::GetDoubles(v, w, m.accel.data(), 3));
      } else if (is("rotation_rate")) {
        NAVI_RETURN_IF_ERROR(json::GetDoubles(v, w, m.rotation_rate.data(), 3));
      } else if (is("orientation")) {
        NAVI_RETURN_IF_ERROR(json::GetDoubles(v, w, m.orientation.data(), 4));
      }
    }
    if (!has_utime) return Status::InvalidData("{}: row {}: missing field 'utime'", path, row);
    out.push_back(m);
    return Status::Ok();
  }));
  if (out.empty()) return Status::InvalidData("{}: no pose messages", path);
  std::stable_sort(out.begin(), out.end(), [](const CanPose& a, const CanPose& b) { return a.utime < b.utime; });
  return out;
}

int64_t NearestMessage(const std::vector<CanPose>& messages, int64_t t_us) {
  if (messages.empty()) return -1;
  auto it = std::lower_bound(messages.begin(), messages.end(), t_us,
                             [](const CanPose& m, int64_t t) { return m.utime < t; });
  if (it == messages.end()) return static_cast<int64_t>(messages.size()) - 1;
  const int64_t hi = it - messages.begin();
  if (hi == 0) return 0;
  // Ties go to the earlier message.
  return (t_us - messages[hi - 1].utime) <= (messages[hi].utime - t_us) ? hi - 1 : hi;
}

EgoState EgoStateFromCan(const CanPose& m) {
  EgoState s;
  s.speed_mps = std::hypot(m.vel[0], m.vel[1]);
  s.accel_mps2[0] = m.accel[0];
  s.accel_mps2[1] = m.accel[1];
  s.yaw_rate_rps = m.rotation_rate[2];
  return s;
}

}  // namespace navidrive::nusc
