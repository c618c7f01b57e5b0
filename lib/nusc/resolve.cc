// Database::Resolve: every token reference between the loaded tables becomes a row index, and
// the derived per-scene and per-sample lists are built, each step failing on the first dangling
// token or broken time order it meets.
#include "nusc/tables.h"

#include <algorithm>

namespace navidrive::nusc {
namespace {

Status Dangling(std::string_view table, std::string_view token, const char* field, std::string_view target,
                std::string_view target_table) {
  return Status::InvalidData("{}.json: {} {}: {} '{}' is not in {}.json", table, table, token, field, target,
                             target_table);
}

template <typename Rows>
Status BuildIndex(const Rows& rows, TokenIndex* index, std::string_view table) {
  index->Reserve(rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    if (!index->Insert(rows[i].token, static_cast<int32_t>(i))) {
      return Status::InvalidData("{}.json: token {} appears twice", table, rows[i].token);
    }
  }
  return Status::Ok();
}

// The indexes only Resolve uses; the Database keeps those of scenes and samples.
struct TableIndexes {
  TokenIndex ego_pose, calibrated_sensor, sensor, instance, category, log;
};

Status LinkScenes(std::vector<Scene>& scenes, const TokenIndex& log_index, bool has_logs, TokenIndex* name_index) {
  for (size_t i = 0; i < scenes.size(); ++i) {
    if (!name_index->Insert(scenes[i].name, static_cast<int32_t>(i))) {
      return Status::InvalidData("scene.json: scene name {} appears twice", scenes[i].name);
    }
    if (has_logs) {
      scenes[i].log = log_index.Find(scenes[i].log_token);
      if (scenes[i].log < 0) return Dangling("scene", scenes[i].token, "log_token", scenes[i].log_token, "log");
    }
  }
  return Status::Ok();
}

// calibrated_sensor -> sensor, sample -> scene, and every scene's first sample.
Status LinkSensorsAndSamples(Database& db, const TokenIndex& scene_index, const TokenIndex& sample_index,
                             const TableIndexes& idx) {
  for (CalibratedSensor& c : db.calibrated_sensors) {
    c.sensor = idx.sensor.Find(c.sensor_token);
    if (c.sensor < 0) return Dangling("calibrated_sensor", c.token, "sensor_token", c.sensor_token, "sensor");
  }
  for (Sample& s : db.samples) {
    s.scene = scene_index.Find(s.scene_token);
    if (s.scene < 0) return Dangling("sample", s.token, "scene_token", s.scene_token, "scene");
  }
  for (const Scene& s : db.scenes) {
    if (sample_index.Find(s.first_sample_token) < 0) {
      return Dangling("scene", s.token, "first_sample_token", s.first_sample_token, "sample");
    }
  }
  return Status::Ok();
}

// sample_data -> sample, ego_pose and calibrated_sensor; each sample's keyframe per channel slot.
Status LinkSampleData(Database& db, const TokenIndex& sample_index, const TableIndexes& idx) {
  db.sample_slots.assign(db.samples.size(), {});
  for (auto& slots : db.sample_slots) slots.fill(-1);
  for (size_t i = 0; i < db.sample_data.size(); ++i) {
    SampleData& d = db.sample_data[i];
    d.sample = sample_index.Find(d.sample_token);
    if (d.sample < 0) return Dangling("sample_data", d.token, "sample_token", d.sample_token, "sample");
    d.ego_pose = idx.ego_pose.Find(d.ego_pose_token);
    if (d.ego_pose < 0) return Dangling("sample_data", d.token, "ego_pose_token", d.ego_pose_token, "ego_pose");
    d.calibrated_sensor = idx.calibrated_sensor.Find(d.calibrated_sensor_token);
    if (d.calibrated_sensor < 0) {
      return Dangling("sample_data", d.token, "calibrated_sensor_token", d.calibrated_sensor_token,
                      "calibrated_sensor");
    }
    if (!d.is_key_frame) continue;
    const std::string& channel = db.sensors[db.calibrated_sensors[d.calibrated_sensor].sensor].channel;
    const int slot = ChannelSlot(channel);
    if (slot < 0) continue;
    int32_t& dst = db.sample_slots[d.sample][slot];
    if (dst >= 0) {
      return Status::InvalidData("sample_data.json: sample {} has two {} keyframes ({} and {})", d.sample_token,
                                 channel, db.sample_data[dst].token, d.token);
    }
    dst = static_cast<int32_t>(i);
  }
  return Status::Ok();
}

// sample_annotation -> sample and instance (each sample's annotations), instance -> category.
Status LinkAnnotations(Database& db, const TokenIndex& sample_index, const TableIndexes& idx) {
  db.sample_annotations.assign(db.samples.size(), {});
  for (size_t i = 0; i < db.annotations.size(); ++i) {
    SampleAnnotation& a = db.annotations[i];
    a.sample = sample_index.Find(a.sample_token);
    if (a.sample < 0) return Dangling("sample_annotation", a.token, "sample_token", a.sample_token, "sample");
    if (!db.instances.empty()) {
      a.instance = idx.instance.Find(a.instance_token);
      if (a.instance < 0) {
        return Dangling("sample_annotation", a.token, "instance_token", a.instance_token, "instance");
      }
    }
    db.sample_annotations[a.sample].push_back(static_cast<int32_t>(i));
  }
  for (Instance& inst : db.instances) {
    if (db.categories.empty()) break;
    inst.category = idx.category.Find(inst.category_token);
    if (inst.category < 0) return Dangling("instance", inst.token, "category_token", inst.category_token, "category");
  }
  return Status::Ok();
}

// Time runs forward along every next link.
Status CheckNextLinks(const Database& db, const TokenIndex& sample_index) {
  for (const Sample& s : db.samples) {
    if (s.next.empty()) continue;
    const int32_t n = sample_index.Find(s.next);
    if (n < 0) return Dangling("sample", s.token, "next", s.next, "sample");
    if (db.samples[n].timestamp <= s.timestamp) {
      return Status::InvalidData("{}: timestamps are not monotonic: sample {} (t = {}) has next {} (t = {})",
                                 db.TablePath("sample"), s.token, s.timestamp, s.next, db.samples[n].timestamp);
    }
  }
  return Status::Ok();
}

// Keyframes of each scene in time order; the next-chain must agree with that order.
Status OrderSceneSamples(Database& db) {
  const std::vector<Sample>& samples = db.samples;
  db.scene_samples.assign(db.scenes.size(), {});
  for (size_t i = 0; i < samples.size(); ++i) db.scene_samples[samples[i].scene].push_back(static_cast<int32_t>(i));
  for (size_t s = 0; s < db.scenes.size(); ++s) {
    auto& list = db.scene_samples[s];
    std::stable_sort(list.begin(), list.end(),
                     [&](int32_t a, int32_t b) { return samples[a].timestamp < samples[b].timestamp; });
    for (size_t k = 1; k < list.size(); ++k) {
      const Sample& a = samples[list[k - 1]];
      const Sample& b = samples[list[k]];
      if (a.timestamp == b.timestamp) {
        return Status::InvalidData("{}: scene {}: samples {} and {} have the same timestamp {}",
                                   db.TablePath("sample"), db.scenes[s].name, a.token, b.token, a.timestamp);
      }
      if (!a.next.empty() && a.next != b.token) {
        return Status::InvalidData(
            "{}: scene {}: timestamps are not monotonic along the sample chain: sample {} (t = {}) has next {}, but "
            "the next sample in time is {} (t = {})",
            db.TablePath("sample"), db.scenes[s].name, a.token, a.timestamp, a.next, b.token, b.timestamp);
      }
    }
  }
  return Status::Ok();
}

}  // namespace

Status Database::Resolve() {
  TableIndexes idx;
  NAVI_RETURN_IF_ERROR(BuildIndex(scenes, &scene_index_, "scene"));
  NAVI_RETURN_IF_ERROR(BuildIndex(samples, &sample_index_, "sample"));
  NAVI_RETURN_IF_ERROR(BuildIndex(ego_poses, &idx.ego_pose, "ego_pose"));
  NAVI_RETURN_IF_ERROR(BuildIndex(calibrated_sensors, &idx.calibrated_sensor, "calibrated_sensor"));
  NAVI_RETURN_IF_ERROR(BuildIndex(sensors, &idx.sensor, "sensor"));
  NAVI_RETURN_IF_ERROR(BuildIndex(instances, &idx.instance, "instance"));
  NAVI_RETURN_IF_ERROR(BuildIndex(categories, &idx.category, "category"));
  NAVI_RETURN_IF_ERROR(BuildIndex(logs, &idx.log, "log"));
  NAVI_RETURN_IF_ERROR(LinkScenes(scenes, idx.log, !logs.empty(), &scene_name_index_));
  NAVI_RETURN_IF_ERROR(LinkSensorsAndSamples(*this, scene_index_, sample_index_, idx));
  NAVI_RETURN_IF_ERROR(LinkSampleData(*this, sample_index_, idx));
  NAVI_RETURN_IF_ERROR(LinkAnnotations(*this, sample_index_, idx));
  NAVI_RETURN_IF_ERROR(CheckNextLinks(*this, sample_index_));
  return OrderSceneSamples(*this);
}

}  // namespace navidrive::nusc
