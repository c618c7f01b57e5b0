#include "clip/slicer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <condition_variable>
#include <ctime>
#include <map>
#include <mutex>
#include <optional>
#include <stop_token>
#include <thread>

#include <fmt/core.h>

#include "clip/navidrive_jsonl.h"
#include "command/command.h"
#include "nusc/can_bus.h"
#include "nusc/splits.h"
#include "nusc/tables.h"
#include "shard/declared.h"
#include "shard/writer.h"
#include "util/cli.h"
#include "util/file.h"
#include "util/hash.h"
#include "util/logging.h"
#include "util/progress.h"

namespace navidrive::clip {
namespace {

using nusc::Database;
using shard::DataType;
using shard::Field;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Wall and this thread's CPU seconds since the previous call (the -v timing breakdown; CPU
// time stays meaningful when other jobs share the machine).
class Lap {
 public:
  std::string operator()() {
    const auto now = std::chrono::steady_clock::now();
    const double cpu = ThreadCpu();
    const std::string s = fmt::format("{:.2f} s ({:.2f} s CPU on the main thread)",
                                      std::chrono::duration<double>(now - last_).count(), cpu - last_cpu_);
    last_ = now;
    last_cpu_ = cpu;
    return s;
  }

 private:
  static double ThreadCpu() {
    timespec ts{};
    ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
  }
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
  double last_cpu_ = ThreadCpu();
};

shard::Schema ClipsSchema(const shard::DeclaredSchema& declared) {
  shard::Schema s = declared.ToSchema();
  auto add = [&](std::string name, DataType type, bool nullable, std::string description) {
    s.fields.push_back(Field{std::move(name), std::move(type), nullable, {{"description", std::move(description)}}});
  };
  add("scene_token", DataType::Utf8(), false, "nuScenes scene token");
  add("location", DataType::Utf8(), true, "log location, e.g. boston-seaport; null without a log table");
  add("ego_pose_world", DataType::FixedSizeList(DataType::Float64(), 7, false), false,
      "current LIDAR_TOP ego pose, ego -> world: tx, ty, tz, qw, qx, qy, qz");
  add("lidar_path", DataType::Utf8(), false, "LIDAR_TOP keyframe file, relative to the dataroot");
  add("keyframe_time_s", DataType::FixedSizeList(DataType::Float64(), kNumPast + kNumFuture, false), false,
      "time of each wp_past then wp_future keyframe's LIDAR_TOP ego pose minus the current one's (s): nominally "
      "-2.0 ... -0.5, 0.5 ... 6.0; nuScenes keyframes come every 0.45-0.55 s, so the waypoints are where the car was "
      "at these times");
  add("image_paths", DataType::FixedSizeList(DataType::Utf8(), nusc::kNumCameras, true), false,
      "keyframe image of CAM_BACK, CAM_BACK_LEFT, CAM_FRONT_LEFT, CAM_FRONT, CAM_FRONT_RIGHT, CAM_BACK_RIGHT "
      "(relative to the dataroot); null items for absent cameras");
  add("cam_intrinsic", DataType::FixedSizeList(DataType::Float64(), 9 * nusc::kNumCameras, false), false,
      "6 cameras (image_paths order) x row-major 3x3 intrinsic matrix; NaN for absent cameras");
  add("cam_extrinsic", DataType::FixedSizeList(DataType::Float64(), 7 * nusc::kNumCameras, false), false,
      "6 cameras x sensor -> ego pose (tx, ty, tz, qw, qx, qy, qz); NaN for absent cameras");
  std::vector<Field> agent_fields = {
      {"frame", DataType::Int8(), false, {}},
      {"instance_token", DataType::Utf8(), false, {}},
      {"category", DataType::Utf8(), false, {}},
      {"x", DataType::Float64(), false, {}},
      {"y", DataType::Float64(), false, {}},
      {"z", DataType::Float64(), false, {}},
      {"width", DataType::Float64(), false, {}},
      {"length", DataType::Float64(), false, {}},
      {"height", DataType::Float64(), false, {}},
      {"yaw", DataType::Float64(), false, {}},
      {"visibility", DataType::Int8(), false, {}},
  };
  Field agents{"agents", DataType::List(DataType::Struct(std::move(agent_fields)), false), false,
               {{"description",
                 "annotated agents with visibility >= min_visibility within agent_radius_m of the ego at the "
                 "current keyframe (frame 0) and each future keyframe (frame 1..12); centre (x, y, z), yaw in the "
                 "current ego frame; size in m; sorted by frame, then distance"},
                {"unit", "m, rad"}}};
  s.fields.push_back(std::move(agents));
  return s;
}

// Reads the scenes' CAN bus pose files on a thread of its own, in the order the slicer asks for
// them, at most kAhead scenes ahead of it: parsing them overlaps the table loading and the window
// building instead of adding to them. Results (the poses, or the error the slicer would have met
// reading the file itself) are handed out by scene name.
class CanPrefetcher {
 public:
  static constexpr size_t kAhead = 48;

  CanPrefetcher(std::string dataroot, std::vector<std::string> scenes)
      : dataroot_(std::move(dataroot)), scenes_(std::move(scenes)), results_(scenes_.size()), taken_(scenes_.size()) {
    for (size_t i = 0; i < scenes_.size(); ++i) order_.emplace(scenes_[i], i);
    thread_ = std::jthread([this](std::stop_token stop) { Run(stop); });
  }
  ~CanPrefetcher() {
    {
      // Under the lock, so the reader cannot miss it between testing its wait condition and waiting.
      std::lock_guard lock(mu_);
      thread_.request_stop();
    }
    cv_.notify_all();
  }

  // What LoadCanPoses(dataroot, scene) returns; nullopt when the scene is not one this
  // prefetcher reads, or was taken already (the caller then reads the file itself).
  std::optional<Result<std::vector<nusc::CanPose>>> Take(const std::string& scene) {
    auto it = order_.find(scene);
    if (it == order_.end()) return std::nullopt;
    const size_t i = it->second;
    std::unique_lock lock(mu_);
    if (taken_[i]) return std::nullopt;
    taken_[i] = true;
    consumed_ = std::max(consumed_, i + 1);
    cv_.notify_all();
    cv_.wait(lock, [&] { return results_[i].has_value(); });
    std::optional<Result<std::vector<nusc::CanPose>>> out = std::move(results_[i]);
    results_[i].reset();
    return out;
  }

 private:
  void Run(std::stop_token stop) {
    for (size_t i = 0; i < scenes_.size(); ++i) {
      {
        std::unique_lock lock(mu_);
        cv_.wait(lock, [&] { return stop.stop_requested() || i < consumed_ + kAhead; });
        if (stop.stop_requested()) return;
      }
      auto poses = nusc::LoadCanPoses(dataroot_, scenes_[i]);
      std::lock_guard lock(mu_);
      results_[i].emplace(std::move(poses));
      cv_.notify_all();
    }
  }

  std::string dataroot_;
  std::vector<std::string> scenes_;
  std::map<std::string, size_t> order_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::optional<Result<std::vector<nusc::CanPose>>>> results_;
  std::vector<bool> taken_;
  size_t consumed_ = 0;  // scenes [0, consumed_) were asked for or passed over
  std::jthread thread_;  // last: joined before the members it uses go
};

struct SceneInputs {
  const nusc::Scene* scene;
  std::vector<int32_t> keyframes;  // sample indices in time order
  std::vector<nusc::Pose> poses;   // LIDAR_TOP ego pose per keyframe
  std::vector<int64_t> pose_time_us;
  std::vector<nusc::CanPose> can;  // empty: none
  std::string can_path;
};

struct Window {
  double wp_past[kNumPast * 3];
  double wp_future[kNumFuture * 3];
  double keyframe_time_s[kNumPast + kNumFuture];
  nusc::EgoState ego;
  bool from_can = false;
};

void EgoStateFromPoses(const SceneInputs& in, int c, Window* w) {
  // Past keyframes c-1 and c-2 in the current frame: wp_past[3] and wp_past[2].
  const double* p1 = w->wp_past + 3 * 3;
  const double* p2 = w->wp_past + 2 * 3;
  const double dt0 = (in.pose_time_us[c] - in.pose_time_us[c - 1]) * 1e-6;
  const double dt1 = (in.pose_time_us[c - 1] - in.pose_time_us[c - 2]) * 1e-6;
  const double v0[2] = {(0 - p1[0]) / dt0, (0 - p1[1]) / dt0};
  const double v1[2] = {(p1[0] - p2[0]) / dt1, (p1[1] - p2[1]) / dt1};
  const double dtm = 0.5 * (dt0 + dt1);
  w->ego.speed_mps = std::hypot(v0[0], v0[1]);
  w->ego.accel_mps2[0] = (v0[0] - v1[0]) / dtm;
  w->ego.accel_mps2[1] = (v0[1] - v1[1]) / dtm;
  w->ego.yaw_rate_rps = nusc::WrapAngle(0 - p1[2]) / dt0;
}

std::string ParamsJson(const SliceOptions& o) {
  const char* mode = o.ego_state == EgoStateMode::kAuto ? "auto" : o.ego_state == EgoStateMode::kCanBus ? "can_bus" : "ego_pose";
  std::string scenes;
  for (size_t i = 0; i < o.scenes.size(); ++i) scenes += fmt::format("{}\"{}\"", i ? ", " : "", o.scenes[i]);
  return fmt::format(
      R"({{"version": "{}", "split": "{}", "scenes": [{}], "ego_state": "{}", "max_can_gap_s": {}, "exclude_can_blacklist": {}, "agents": {}, "agent_radius_m": {}, "min_visibility": {}, "max_heading_step_rad": {}, "drop_heading_jumps": {}, "num_past": {}, "num_future": {}}})",
      o.version, o.split, scenes, mode, o.max_can_gap_s, o.exclude_can_blacklist, o.agents, o.agent_radius_m,
      o.min_visibility, o.max_heading_step_rad, o.drop_heading_jumps, kNumPast, kNumFuture);
}

Result<std::string> HashTables(const Database& db) {
  Hasher h;
  for (const char* t : {"scene", "sample", "sample_data", "ego_pose", "calibrated_sensor", "sensor", "log",
                        "sample_annotation", "instance", "category"}) {
    const std::string path = db.TablePath(t);
    std::string file_hash = db.TableHash(t);  // hashed while loading, else read again
    if (file_hash.empty()) {
      std::error_code ec;
      if (!std::filesystem::exists(path, ec)) continue;
      ASSIGN_OR_RETURN(file_hash, HashFile(path));
    }
    h.Update(std::string(t) + "=" + file_hash + ";");
  }
  return h.HexDigest();
}

}  // namespace

Result<EgoStateMode> ParseEgoStateMode(std::string_view text) {
  if (text == "auto") return EgoStateMode::kAuto;
  if (text == "can_bus") return EgoStateMode::kCanBus;
  if (text == "ego_pose") return EgoStateMode::kEgoPose;
  return Status::InvalidArgument("--ego-state '{}': expected auto, can_bus or ego_pose", text);
}

bool SliceOptions::Check(std::string* why) const {
  if (dataroot.empty()) return *why = "--dataroot is required", false;
  if (version.empty()) return *why = "--version is required", false;
  if (out_path.empty()) return *why = "--out is required", false;
  if (!split.empty() && !scenes.empty()) return *why = "give --split or --scenes, not both", false;
  if (!split.empty() && std::find(nusc::SplitNames().begin(), nusc::SplitNames().end(), split) == nusc::SplitNames().end()) {
    return *why = "--split must be one of train, val, mini_train, mini_val", false;
  }
  if (!(max_can_gap_s > 0)) return *why = "--max-can-gap-s must be > 0", false;
  if (!(agent_radius_m > 0)) return *why = "--agent-radius-m must be > 0", false;
  if (min_visibility < 0 || min_visibility > 4) return *why = "--min-visibility must be 0..4", false;
  if (!(max_heading_step_rad >= 0)) return *why = "--max-heading-step must be >= 0 (0: no check)", false;
  return true;
}

Status RunSlice(const SliceOptions& o, SliceStats* stats_out) {
  RETURN_IF_ERROR(cli::CheckOptions(o));
  Lap lap;
  nusc::LoadOptions load;
  load.annotations = o.agents;
  const bool skip_blacklist = o.exclude_can_blacklist || o.ego_state == EgoStateMode::kCanBus;
  // The CAN bus files of a split's (or the listed) scenes, in the slicing order (by name), are
  // read meanwhile; with neither, every scene of the dataroot, known once the tables are loaded.
  std::unique_ptr<CanPrefetcher> can_prefetch;
  auto start_can_prefetch = [&](std::vector<std::string> names) {
    if (o.ego_state == EgoStateMode::kEgoPose) return;
    std::sort(names.begin(), names.end());
    names.erase(std::unique(names.begin(), names.end()), names.end());
    std::erase_if(names, [&](const std::string& n) { return skip_blacklist && nusc::IsCanBlacklisted(n); });
    can_prefetch = std::make_unique<CanPrefetcher>(o.dataroot, std::move(names));
  };
  if (!o.split.empty()) {
    ASSIGN_OR_RETURN(std::vector<std::string> names, nusc::SplitScenes(o.split));
    start_can_prefetch(std::move(names));
  } else if (!o.scenes.empty()) {
    start_can_prefetch(o.scenes);
  }
  ASSIGN_OR_RETURN(auto db, Database::Load(o.dataroot, o.version, load));
  log::Debug("timing: tables loaded and indexed in {}", lap());
  SliceStats stats;

  // Scenes: the split's / the list's that the dataroot has, else all, in name order.
  std::vector<int32_t> scene_ids;
  std::vector<std::string> wanted = o.scenes;
  if (!o.split.empty()) {
    ASSIGN_OR_RETURN(wanted, nusc::SplitScenes(o.split));
  }
  if (wanted.empty()) {
    for (size_t i = 0; i < db->scenes.size(); ++i) scene_ids.push_back(static_cast<int32_t>(i));
  } else {
    for (const std::string& name : wanted) {
      const int32_t id = db->FindSceneByName(name);
      if (id < 0) {
        ++stats.scenes_missing;
        if (!o.scenes.empty()) return Status::NotFound("{}: no scene named {}", db->TablePath("scene"), name);
        continue;
      }
      scene_ids.push_back(id);
    }
  }
  std::sort(scene_ids.begin(), scene_ids.end(),
            [&](int32_t a, int32_t b) { return db->scenes[a].name < db->scenes[b].name; });
  if (stats.scenes_missing > 0) {
    log::Warn("{} of the {} scenes of split {} are not in {}", stats.scenes_missing, wanted.size(), o.split,
              db->TablePath("scene"));
  }
  if (scene_ids.empty()) return Status::NotFound("{}: no scenes selected", db->TablePath("scene"));
  if (!can_prefetch) {
    std::vector<std::string> names;
    for (int32_t id : scene_ids) names.push_back(db->scenes[id].name);
    start_can_prefetch(std::move(names));
  }

  ASSIGN_OR_RETURN(const shard::DeclaredSchema* declared, shard::FindDeclaredSchema("clips"));
  shard::Schema schema = ClipsSchema(*declared);
  shard::ShardMetadata meta = declared->BaseMetadata("nusc-slice");
  meta.params_json = ParamsJson(o);
  ASSIGN_OR_RETURN(std::string tables_hash, HashTables(*db));
  meta.input_hashes = {{"dataroot_tables", tables_hash}};
  log::Debug("timing: table hashes in {}", lap());
  meta.StampOnto(&schema);
  ASSIGN_OR_RETURN(auto writer, shard::ShardWriter::Open(o.out_path, schema));
  std::unique_ptr<AtomicFile> jsonl;
  if (!o.navidrive_jsonl.empty()) {
    ASSIGN_OR_RETURN(jsonl, AtomicFile::Create(o.navidrive_jsonl));
  }

  auto& col_token = writer->column<shard::StringBuilder>("token");
  auto& col_scene = writer->column<shard::StringBuilder>("scene_name");
  auto& col_ts = writer->column<shard::NumericBuilder<int64_t>>("timestamp_us");
  auto& col_past = writer->column<shard::FixedSizeListBuilder>("wp_past");
  auto& col_future = writer->column<shard::FixedSizeListBuilder>("wp_future");
  auto& col_speed = writer->column<shard::NumericBuilder<double>>("speed_mps");
  auto& col_accel = writer->column<shard::FixedSizeListBuilder>("accel_mps2");
  auto& col_yaw_rate = writer->column<shard::NumericBuilder<double>>("yaw_rate_rps");
  auto& col_source = writer->column<shard::StringBuilder>("ego_state_source");
  auto& col_scene_token = writer->column<shard::StringBuilder>("scene_token");
  auto& col_location = writer->column<shard::StringBuilder>("location");
  auto& col_pose = writer->column<shard::FixedSizeListBuilder>("ego_pose_world");
  auto& col_lidar = writer->column<shard::StringBuilder>("lidar_path");
  auto& col_keyframe_time = writer->column<shard::FixedSizeListBuilder>("keyframe_time_s");
  auto& col_images = writer->column<shard::FixedSizeListBuilder>("image_paths");
  auto& col_intrinsic = writer->column<shard::FixedSizeListBuilder>("cam_intrinsic");
  auto& col_extrinsic = writer->column<shard::FixedSizeListBuilder>("cam_extrinsic");
  auto& col_agents = writer->column<shard::ListBuilder>("agents");
  auto& agent = col_agents.child_as<shard::StructBuilder>();
  // The agent struct's fields, looked up once (child_as is a checked cast).
  auto& agent_frame = agent.child_as<shard::NumericBuilder<int8_t>>(0);
  auto& agent_instance = agent.child_as<shard::StringBuilder>(1);
  auto& agent_category = agent.child_as<shard::StringBuilder>(2);
  auto& agent_x = agent.child_as<shard::NumericBuilder<double>>(3);
  auto& agent_y = agent.child_as<shard::NumericBuilder<double>>(4);
  auto& agent_z = agent.child_as<shard::NumericBuilder<double>>(5);
  auto& agent_width = agent.child_as<shard::NumericBuilder<double>>(6);
  auto& agent_length = agent.child_as<shard::NumericBuilder<double>>(7);
  auto& agent_height = agent.child_as<shard::NumericBuilder<double>>(8);
  auto& agent_yaw = agent.child_as<shard::NumericBuilder<double>>(9);
  auto& agent_visibility = agent.child_as<shard::NumericBuilder<int8_t>>(10);
  auto& images = col_images.child_as<shard::StringBuilder>();
  // Per keyframe of the current scene: its annotations that pass the visibility and radius
  // filters in that keyframe's own ego frame, nearest first (a keyframe is in up to 13 windows).
  struct Candidate {
    double dist;
    int32_t ann;
    nusc::Mat3 rotation;  // the box's, worked out once for the up to 13 windows it is in
  };
  std::vector<std::vector<Candidate>> candidates;
  std::vector<std::string> image_paths;

  const int64_t max_gap_us = static_cast<int64_t>(std::llround(o.max_can_gap_s * 1e6));
  command::Thresholds thresholds;

  auto category_of = [&](const nusc::SampleAnnotation& ann) -> std::string_view {
    if (ann.instance >= 0 && db->instances[ann.instance].category >= 0) {
      return db->categories[db->instances[ann.instance].category].name;
    }
    return {};
  };
  // Whether an annotation is an agent of its own keyframe (pose = that keyframe's ego pose).
  auto is_agent = [&](const nusc::SampleAnnotation& ann, const nusc::Frame& own_frame, double* dist) {
    if (ann.visibility < o.min_visibility) return false;
    const nusc::Vec3 own = nusc::ToFrame(own_frame, ann.translation);
    *dist = std::hypot(own[0], own[1]);
    return *dist <= o.agent_radius_m;
  };
  if (o.agents) {
    // The agents column holds most of the shard (~5 M boxes on trainval train). Counting its boxes
    // and string bytes first lets its buffers be allocated once at their final size: grown by
    // doubling they would be copied and zeroed twice over (~0.5 s and ~0.5 GB more at that size).
    int64_t boxes = 0, instance_bytes = 0, category_bytes = 0;
    std::vector<int64_t> count, ibytes, cbytes;
    for (int32_t scene_id : scene_ids) {
      if (skip_blacklist && nusc::IsCanBlacklisted(db->scenes[scene_id].name)) continue;
      const std::vector<int32_t>& keyframes = db->scene_samples[scene_id];
      const int n = static_cast<int>(keyframes.size());
      if (n < kWindow) continue;
      count.assign(n, 0), ibytes.assign(n, 0), cbytes.assign(n, 0);
      for (int k = 0; k < n; ++k) {
        const int32_t sd = db->sample_slots[keyframes[k]][nusc::kLidarSlot];
        if (sd < 0) break;  // an error the slicing loop reports
        const nusc::Frame own_frame = nusc::MakeFrame(db->ego_poses[db->sample_data[sd].ego_pose].pose);
        for (int32_t a : db->sample_annotations[keyframes[k]]) {
          const nusc::SampleAnnotation& ann = db->annotations[a];
          double dist;
          if (!is_agent(ann, own_frame, &dist)) continue;
          ++count[k];
          ibytes[k] += static_cast<int64_t>(ann.instance_token.size());
          cbytes[k] += static_cast<int64_t>(category_of(ann).size());
        }
      }
      for (int c = kNumPast; c + kNumFuture < n; ++c) {
        for (int f = 0; f <= kNumFuture; ++f) {
          boxes += count[c + f], instance_bytes += ibytes[c + f], category_bytes += cbytes[c + f];
        }
      }
    }
    // Buffers get their capacity from one bulk append each (of zeros), then Reset() empties them
    // and keeps it. Strings stay under the 2 GiB a batch can hold, or the appends fail below.
    if (boxes > 0 && instance_bytes < (int64_t{1} << 31) && category_bytes < (int64_t{1} << 31)) {
      const std::vector<char> zeros(static_cast<size_t>(std::max({boxes * 8, instance_bytes, category_bytes})));
      agent_frame.AppendValues(reinterpret_cast<const int8_t*>(zeros.data()), boxes);
      agent_visibility.AppendValues(reinterpret_cast<const int8_t*>(zeros.data()), boxes);
      for (auto* b : {&agent_x, &agent_y, &agent_z, &agent_width, &agent_length, &agent_height, &agent_yaw}) {
        b->AppendValues(reinterpret_cast<const double*>(zeros.data()), boxes);
      }
      for (auto [b, bytes] : {std::pair{&agent_instance, instance_bytes}, std::pair{&agent_category, category_bytes}}) {
        RETURN_IF_ERROR(b->Append(std::string_view(zeros.data(), static_cast<size_t>(bytes))));
        for (int64_t i = 1; i < boxes; ++i) RETURN_IF_ERROR(b->Append({}));
      }
      col_agents.Reset();
    }
  }

  Progress progress("slicing scenes", static_cast<int64_t>(scene_ids.size()), "scenes");
  for (int32_t scene_id : scene_ids) {
    progress.Add(1);
    SceneInputs in;
    in.scene = &db->scenes[scene_id];
    const std::string& name = in.scene->name;
    if (skip_blacklist && nusc::IsCanBlacklisted(name)) {
      ++stats.scenes_blacklisted;
      continue;
    }
    in.keyframes = db->scene_samples[scene_id];
    const int n = static_cast<int>(in.keyframes.size());
    if (n < kWindow) {
      ++stats.scenes_too_short;
      log::Debug("{}: {} keyframes, fewer than a window of {}: skipped", name, n, kWindow);
      continue;
    }
    for (int32_t s : in.keyframes) {
      const int32_t sd = db->sample_slots[s][nusc::kLidarSlot];
      if (sd < 0) {
        return Status::InvalidData("{}: sample {} of {} has no LIDAR_TOP keyframe", db->TablePath("sample_data"),
                                   db->samples[s].token, name);
      }
      const nusc::EgoPose& ep = db->ego_poses[db->sample_data[sd].ego_pose];
      in.poses.push_back(ep.pose);
      in.pose_time_us.push_back(ep.timestamp);
    }
    if (o.ego_state != EgoStateMode::kEgoPose) {
      auto prefetched = can_prefetch ? can_prefetch->Take(name) : std::nullopt;
      auto can = prefetched ? std::move(*prefetched) : nusc::LoadCanPoses(o.dataroot, name);
      if (can.ok()) {
        in.can = std::move(can).value();
        in.can_path = nusc::CanPosePath(o.dataroot, name);
      } else if (can.status().code() != StatusCode::kNotFound || o.ego_state == EgoStateMode::kCanBus) {
        return can.status();
      }
    }
    ++stats.scenes_used;

    if (o.agents) {
      candidates.resize(static_cast<size_t>(n));
      for (int k = 0; k < n; ++k) {
        std::vector<Candidate>& list = candidates[k];
        list.clear();
        const nusc::Frame own_frame = nusc::MakeFrame(in.poses[k]);
        for (int32_t a : db->sample_annotations[in.keyframes[k]]) {
          const nusc::SampleAnnotation& ann = db->annotations[a];
          double dist;
          if (!is_agent(ann, own_frame, &dist)) continue;
          list.push_back({dist, a, nusc::RotationMatrix(ann.rotation)});
        }
        std::stable_sort(list.begin(), list.end(),
                         [](const Candidate& x, const Candidate& y) { return x.dist < y.dist; });
      }
    }

    // Heading steps between consecutive keyframes over the limit: jump_before[k] counts those in
    // [0, k), so a window [c - 4, c + 12] spans one when jump_before[c + 12] > jump_before[c - 4].
    std::vector<int> jump_before(n, 0);
    nusc::RelativePose2 worst{};  // the largest such step, from keyframe worst_k to worst_k + 1
    int worst_k = -1;
    for (int k = 0; k + 1 < n; ++k) {
      const auto step = nusc::Relative(in.poses[k], in.poses[k + 1]);
      const bool jump = o.max_heading_step_rad > 0 && std::abs(step.yaw) > o.max_heading_step_rad;
      jump_before[k + 1] = jump_before[k] + (jump ? 1 : 0);
      if (jump && std::abs(step.yaw) > std::abs(worst.yaw)) worst = step, worst_k = k;
    }
    int64_t scene_jump_windows = 0;

    for (int c = kNumPast; c + kNumFuture < n; ++c) {
      if (jump_before[c + kNumFuture] > jump_before[c - kNumPast]) {
        ++scene_jump_windows;
        ++stats.windows_heading_jump;
        if (o.drop_heading_jumps) {
          ++stats.windows_dropped;
          continue;
        }
      }
      Window w;
      const nusc::Pose& cur = in.poses[c];
      for (int j = 0; j < kNumPast; ++j) {
        const auto r = nusc::Relative(cur, in.poses[c - kNumPast + j]);
        w.wp_past[3 * j] = r.x, w.wp_past[3 * j + 1] = r.y, w.wp_past[3 * j + 2] = r.yaw;
      }
      for (int j = 0; j < kNumFuture; ++j) {
        const auto r = nusc::Relative(cur, in.poses[c + 1 + j]);
        w.wp_future[3 * j] = r.x, w.wp_future[3 * j + 1] = r.y, w.wp_future[3 * j + 2] = r.yaw;
      }
      for (int j = 0; j < kNumPast + kNumFuture; ++j) {
        const int k = j < kNumPast ? c - kNumPast + j : c + 1 + (j - kNumPast);
        w.keyframe_time_s[j] = static_cast<double>(in.pose_time_us[k] - in.pose_time_us[c]) * 1e-6;
      }
      const nusc::Sample& sample = db->samples[in.keyframes[c]];
      if (!in.can.empty()) {
        const int64_t m = nusc::NearestMessage(in.can, in.pose_time_us[c]);
        const int64_t gap = std::llabs(in.can[m].utime - in.pose_time_us[c]);
        if (gap <= max_gap_us) {
          w.ego = nusc::EgoStateFromCan(in.can[m]);
          w.from_can = true;
        } else if (o.ego_state == EgoStateMode::kCanBus) {
          return Status::InvalidData("{}: no pose message within {} s of keyframe {} (t = {} us; nearest is {} s away)",
                                     in.can_path, o.max_can_gap_s, sample.token, in.pose_time_us[c], gap * 1e-6);
        } else {
          ++stats.can_gap_fallbacks;
        }
      }
      if (!w.from_can) EgoStateFromPoses(in, c, &w);

      RETURN_IF_ERROR(col_token.Append(sample.token));
      RETURN_IF_ERROR(col_scene.Append(name));
      col_ts.Append(sample.timestamp);
      col_past.AppendValues(w.wp_past);
      col_future.AppendValues(w.wp_future);
      col_speed.Append(w.ego.speed_mps);
      col_accel.AppendValues(w.ego.accel_mps2);
      col_yaw_rate.Append(w.ego.yaw_rate_rps);
      RETURN_IF_ERROR(col_source.Append(w.from_can ? "can_bus" : "ego_pose"));
      RETURN_IF_ERROR(col_scene_token.Append(in.scene->token));
      if (in.scene->log >= 0) {
        RETURN_IF_ERROR(col_location.Append(db->logs[in.scene->log].location));
      } else {
        col_location.AppendNull();
      }
      const double pose7[7] = {cur.translation[0], cur.translation[1], cur.translation[2], cur.rotation[0],
                               cur.rotation[1],    cur.rotation[2],    cur.rotation[3]};
      col_pose.AppendValues(pose7);
      const auto& slots = db->sample_slots[in.keyframes[c]];
      RETURN_IF_ERROR(col_lidar.Append(db->sample_data[slots[nusc::kLidarSlot]].filename));
      col_keyframe_time.AppendValues(w.keyframe_time_s);

      image_paths.clear();
      double intrinsic[9 * nusc::kNumCameras];
      double extrinsic[7 * nusc::kNumCameras];
      col_images.Append();
      bool all_cameras = true;
      for (int i = 0; i < nusc::kNumCameras; ++i) {
        const int32_t sd = slots[1 + i];
        if (sd < 0) {
          all_cameras = false;
          images.AppendNull();
          std::fill(intrinsic + 9 * i, intrinsic + 9 * i + 9, kNaN);
          std::fill(extrinsic + 7 * i, extrinsic + 7 * i + 7, kNaN);
          continue;
        }
        const nusc::SampleData& d = db->sample_data[sd];
        RETURN_IF_ERROR(images.Append(d.filename));
        image_paths.emplace_back(d.filename);
        const nusc::CalibratedSensor& cs = db->calibrated_sensors[d.calibrated_sensor];
        for (int k = 0; k < 9; ++k) intrinsic[9 * i + k] = cs.has_intrinsic ? cs.intrinsic[k] : kNaN;
        const double e[7] = {cs.pose.translation[0], cs.pose.translation[1], cs.pose.translation[2], cs.pose.rotation[0],
                             cs.pose.rotation[1],    cs.pose.rotation[2],    cs.pose.rotation[3]};
        std::copy(e, e + 7, extrinsic + 7 * i);
      }
      col_intrinsic.AppendValues(intrinsic);
      col_extrinsic.AppendValues(extrinsic);

      col_agents.Append();
      if (o.agents) {
        const nusc::Frame cur_frame = nusc::MakeFrame(cur);
        int64_t num_rows = 0;
        for (int f = 0; f <= kNumFuture; ++f) {
          for (const Candidate& cand : candidates[c + f]) {
            const nusc::SampleAnnotation& ann = db->annotations[cand.ann];
            const auto rel = nusc::Relative(cur_frame, ann.translation, cand.rotation);
            const std::string_view category = category_of(ann);
            agent.Append();
            agent_frame.Append(static_cast<int8_t>(f));
            RETURN_IF_ERROR(agent_instance.Append(ann.instance_token));
            RETURN_IF_ERROR(agent_category.Append(category));
            agent_x.Append(rel.x);
            agent_y.Append(rel.y);
            agent_z.Append(rel.z);
            agent_width.Append(ann.size[0]);
            agent_length.Append(ann.size[1]);
            agent_height.Append(ann.size[2]);
            agent_yaw.Append(rel.yaw);
            agent_visibility.Append(static_cast<int8_t>(ann.visibility));
            ++num_rows;
          }
        }
        stats.agents += num_rows;
      }
      RETURN_IF_ERROR(writer->EndRows(1));

      if (jsonl) {
        ExportRecord rec;
        rec.token = sample.token;
        rec.command = std::string(command::CommandName(
            command::ClassifyEndpoint(w.wp_future[33], w.wp_future[34], thresholds)));
        rec.wp_past = w.wp_past;
        rec.wp_future = w.wp_future;
        rec.speed_mps = w.ego.speed_mps;
        rec.accel_mps2[0] = w.ego.accel_mps2[0];
        rec.accel_mps2[1] = w.ego.accel_mps2[1];
        rec.yaw_rate_rps = w.ego.yaw_rate_rps;
        if (all_cameras) rec.image_paths = std::move(image_paths);
        RETURN_IF_ERROR(jsonl->Write(FormatRecordLine(rec)));
      }
      ++stats.windows;
      ++(w.from_can ? stats.windows_can_bus : stats.windows_ego_pose);
    }
    if (scene_jump_windows > 0) {
      log::Warn("{}: the ego pose heading turns {:.2f} rad between keyframes {} and {} ({:.2f} s apart, {:.3f} m "
                "moved; {} step(s) over --max-heading-step {}): {} window(s) span it, {}",
                name, std::abs(worst.yaw), db->samples[in.keyframes[worst_k]].token,
                db->samples[in.keyframes[worst_k + 1]].token,
                (in.pose_time_us[worst_k + 1] - in.pose_time_us[worst_k]) * 1e-6, std::hypot(worst.x, worst.y),
                jump_before[n - 1], o.max_heading_step_rad, scene_jump_windows,
                o.drop_heading_jumps ? "left out" : "kept (--drop-heading-jumps leaves them out)");
    }
  }
  if (stats.windows == 0) {
    return Status::InvalidData("{}: no windows: every selected scene is shorter than {} keyframes or excluded",
                               db->TablePath("scene"), kWindow);
  }
  log::Debug("timing: slicing (CAN bus, windows, agents, column building) in {}", lap());
  RETURN_IF_ERROR(writer->Finish());
  if (jsonl) RETURN_IF_ERROR(jsonl->Commit());
  log::Debug("timing: shard written in {}", lap());
  progress.Finish();
  log::Info("{} clips from {} scenes -> {} (ego state: {} can_bus, {} ego_pose{}); skipped scenes: {} shorter than {} "
            "keyframes, {} CAN-blacklisted, {} not in the dataroot; {} agent boxes{}",
            stats.windows, stats.scenes_used, o.out_path, stats.windows_can_bus, stats.windows_ego_pose,
            stats.can_gap_fallbacks ? fmt::format(", {} for lack of a CAN message within {} s", stats.can_gap_fallbacks,
                                                  o.max_can_gap_s)
                                    : "",
            stats.scenes_too_short, kWindow, stats.scenes_blacklisted, stats.scenes_missing, stats.agents,
            stats.windows_heading_jump
                ? fmt::format("; {} windows span a heading jump ({} left out)", stats.windows_heading_jump, stats.windows_dropped)
                : "");
  if (stats_out) *stats_out = stats;
  return Status::Ok();
}

}  // namespace navidrive::clip
