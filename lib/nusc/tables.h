// The nuScenes v1.0 tables (DATAROOT/VERSION/<table>.json), parsed with simdjson and indexed by
// token. Required: scene, sample, sample_data, ego_pose, calibrated_sensor, sensor. Optional
// (empty when the file is absent): log, sample_annotation, instance, category, visibility,
// attribute and map (the last two are not needed by any stage and are not read).
//
// Every reference between tables is resolved at load time; a dangling token is an error that
// names the file and the token. By default only keyframe sample_data rows (and the ego poses they
// use) are kept, which is all the slicer needs and a fraction of the memory.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "nusc/geometry.h"
#include "util/status.h"

namespace navidrive::nusc {

namespace internal {
class TableReader;  // tables.cc
}  // namespace internal

// The sensors a clip uses. Cameras are in the order of the paper's released records
// (image_paths): CAM_BACK, CAM_BACK_LEFT, CAM_FRONT_LEFT, CAM_FRONT, CAM_FRONT_RIGHT, CAM_BACK_RIGHT.
inline constexpr int kNumCameras = 6;
inline constexpr std::array<std::string_view, kNumCameras> kCameraChannels = {
    "CAM_BACK", "CAM_BACK_LEFT", "CAM_FRONT_LEFT", "CAM_FRONT", "CAM_FRONT_RIGHT", "CAM_BACK_RIGHT"};
// Channel slots: 0 = LIDAR_TOP, 1 + i = kCameraChannels[i]; -1 = a channel no clip uses (radars).
inline constexpr int kLidarSlot = 0;
inline constexpr int kNumSlots = 1 + kNumCameras;
int ChannelSlot(std::string_view channel);

// The tables with many rows hold their strings as views into the Database's string arena (one
// allocation per MiB instead of one per field); the small ones own theirs.
struct Scene {
  std::string token, name, description, log_token, first_sample_token, last_sample_token;
  int nbr_samples = 0;
  int32_t log = -1;  // index into logs, -1 when the log table is absent
};

struct Sample {
  std::string_view token, scene_token, prev, next;
  int64_t timestamp = 0;
  int32_t scene = -1;
};

struct SampleData {
  std::string_view token, sample_token, ego_pose_token, calibrated_sensor_token, filename;
  int64_t timestamp = 0;
  bool is_key_frame = false;
  int32_t sample = -1, ego_pose = -1, calibrated_sensor = -1;
};

struct EgoPose {
  std::string_view token;
  int64_t timestamp = 0;
  Pose pose;  // ego -> world
};

struct CalibratedSensor {
  std::string token, sensor_token;
  Pose pose;                             // sensor -> ego
  std::array<double, 9> intrinsic{};     // row-major 3x3; all zero when not a camera
  bool has_intrinsic = false;
  int32_t sensor = -1;
};

struct Sensor {
  std::string token, channel, modality;
};

struct SampleAnnotation {
  std::string_view token, sample_token, instance_token;
  int visibility = 0;  // the visibility token as a number (1: 0-40 %, 2: 40-60 %, 3: 60-80 %, 4: 80-100 %)
  Vec3 translation{}, size{};  // world; size = width, length, height
  Quat rotation{1, 0, 0, 0};
  int32_t sample = -1, instance = -1;
};

struct Instance {
  std::string_view token, category_token;
  int32_t category = -1;
};

struct Category {
  std::string token, name;
};

struct Log {
  std::string token, logfile, location;
};

// Append-only string storage: views into it stay valid for its lifetime.
class StringArena {
 public:
  std::string_view Add(std::string_view s);

 private:
  std::vector<std::unique_ptr<char[]>> blocks_;
  char* next_ = nullptr;
  size_t left_ = 0;
};

// token -> row index: open addressing over (hash, key view, value), a few times faster to build
// and probe than std::unordered_map for millions of 32-character tokens. Keys are not copied.
class TokenIndex {
 public:
  void Reserve(size_t n);
  // False (and no change) when the key is already there.
  bool Insert(std::string_view key, int32_t value);
  int32_t Find(std::string_view key) const;  // -1 when absent
  size_t size() const { return size_; }

 private:
  struct Slot {
    uint64_t hash = 0;
    std::string_view key;
    int32_t value = -1;  // -1: empty
  };
  void Grow();
  std::vector<Slot> slots_;
  size_t size_ = 0;
};

struct LoadOptions {
  bool keyframes_only = true;  // drop sweeps (non-keyframe sample_data) and their ego poses
  bool annotations = true;     // read sample_annotation / instance / category / visibility
};

class Database {
 public:
  static Result<std::unique_ptr<Database>> Load(const std::string& dataroot, const std::string& version,
                                                const LoadOptions& options = {});

  const std::string& dataroot() const { return dataroot_; }
  const std::string& version() const { return version_; }
  std::string TablePath(std::string_view table) const;

  std::vector<Scene> scenes;
  std::vector<Sample> samples;
  std::vector<SampleData> sample_data;
  std::vector<EgoPose> ego_poses;
  std::vector<CalibratedSensor> calibrated_sensors;
  std::vector<Sensor> sensors;
  std::vector<SampleAnnotation> annotations;
  std::vector<Instance> instances;
  std::vector<Category> categories;
  std::vector<Log> logs;

  // Derived: each scene's samples sorted by timestamp (strictly increasing, checked at load).
  std::vector<std::vector<int32_t>> scene_samples;
  // Derived: each sample's keyframe sample_data per channel slot (-1 when absent).
  std::vector<std::array<int32_t, kNumSlots>> sample_slots;
  // Derived: each sample's annotations.
  std::vector<std::vector<int32_t>> sample_annotations;

  int32_t FindScene(std::string_view token) const { return Find(scene_index_, token); }
  int32_t FindSceneByName(std::string_view name) const { return Find(scene_name_index_, name); }
  int32_t FindSample(std::string_view token) const { return Find(sample_index_, token); }

  // XXH3-128 of a table file's bytes as read at load time (HashFile's digest); empty when the
  // table was not read.
  std::string TableHash(std::string_view table) const {
    auto it = table_hashes_.find(std::string(table));
    return it == table_hashes_.end() ? std::string() : it->second;
  }

  // "DATAROOT/VERSION/sample_annotation.json" was present (the annotation tables are optional).
  bool has_annotations() const { return has_annotations_; }

 private:
  using Index = TokenIndex;
  static int32_t Find(const Index& index, std::string_view key) { return index.Find(key); }
  // The tables in order (scene, sample, sensor, calibrated_sensor, sample_data, ego_pose, log),
  // and the annotation tables (sample_annotation, instance, category), which a second thread reads.
  Status LoadTables(internal::TableReader& reader);
  Status LoadAnnotationTables(internal::TableReader& reader);
  Status Resolve();

  std::string dataroot_, version_;
  LoadOptions options_;
  Index scene_index_, scene_name_index_, sample_index_;
  bool has_annotations_ = false;
  std::map<std::string, std::string> table_hashes_;
  // One per loading thread; the views in the rows point here.
  StringArena strings_, annotation_strings_;
};

}  // namespace navidrive::nusc
