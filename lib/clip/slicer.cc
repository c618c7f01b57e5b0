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

#include "clip/clips_shard.h"
#include "clip/sample_tokens.h"
#include "clip/slice_report.h"
#include "nusc/can_bus.h"
#include "nusc/splits.h"
#include "nusc/tables.h"
#include "util/cli.h"
#include "util/file.h"
#include "util/hash.h"
#include "util/json.h"
#include "util/logging.h"
#include "util/progress.h"

namespace navidrive::clip {
namespace {

using nusc::Database;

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

// The keyframes a window holds around its current one c: back to c - past, on to c + future
// (the whole 17 in the window protocol).
struct Span {
  int past = kNumPast;
  int future = kNumFuture;
};

struct Window {
  double wp_past[kNumPast * 3];
  double wp_future[kNumFuture * 3];
  double keyframe_time_s[kKeyframeTimeWidth];
  uint8_t valid[kKeyframeTimeWidth];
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


Result<std::string> HashTables(const Database& db) {
  Hasher h;
  for (const char* t : {"scene", "sample", "sample_data", "ego_pose", "calibrated_sensor", "sensor", "log",
                        "sample_annotation", "instance", "category"}) {
    const std::string path = db.TablePath(t);
    std::string file_hash = db.TableHash(t);  // hashed while loading, else read again
    if (file_hash.empty()) {
      std::error_code ec;
      if (!std::filesystem::exists(path, ec)) continue;
      NAVI_ASSIGN_OR_RETURN(file_hash, HashFile(path));
    }
    h.Update(std::string(t) + "=" + file_hash + ";");
  }
  return h.HexDigest();
}

// Per keyframe of the current scene: an annotation that passes the visibility and radius filters
// in that keyframe's own ego frame (a keyframe is in up to 13 windows).
struct Candidate {
  double dist;
  int32_t ann;
  nusc::Mat3 rotation;  // the box's, worked out once for the up to 13 windows it is in
};

// Heading steps between consecutive keyframes over the limit: before[k] counts those in [0, k),
// so a window [c - 4, c + 12] spans one when before[c + 12] > before[c - 4].
struct HeadingJumps {
  std::vector<int> before;
  nusc::RelativePose2 worst{};  // the largest such step, from keyframe worst_k to worst_k + 1
  int worst_k = -1;
  bool Spans(int c, Span span) const { return before[c + span.future] > before[c - span.past]; }
};

HeadingJumps FindHeadingJumps(const std::vector<nusc::Pose>& poses, double max_step_rad) {
  const int n = static_cast<int>(poses.size());
  HeadingJumps j;
  j.before.assign(n, 0);
  for (int k = 0; k + 1 < n; ++k) {
    const auto step = nusc::Relative(poses[k], poses[k + 1]);
    const bool jump = max_step_rad > 0 && std::abs(step.yaw) > max_step_rad;
    j.before[k + 1] = j.before[k] + (jump ? 1 : 0);
    if (jump && std::abs(step.yaw) > std::abs(j.worst.yaw)) j.worst = step, j.worst_k = k;
  }
  return j;
}

// Keyframe j of the window (wp_past's then wp_future's) is c - 4 + j, or c + 1 + (j - 4); one
// outside the span repeats the nearest held pose, with a NaN time and valid 0.
void FillWaypoints(const SceneInputs& in, int c, Span span, Window* w) {
  const nusc::Pose& cur = in.poses[c];
  for (int j = 0; j < kKeyframeTimeWidth; ++j) {
    const int want = j < kNumPast ? c - kNumPast + j : c + 1 + (j - kNumPast);
    const int k = std::clamp(want, c - span.past, c + span.future);
    const auto r = nusc::Relative(cur, in.poses[k]);
    double* wp = j < kNumPast ? w->wp_past + 3 * j : w->wp_future + 3 * (j - kNumPast);
    wp[0] = r.x, wp[1] = r.y, wp[2] = r.yaw;
    w->valid[j] = k == want ? 1 : 0;
    w->keyframe_time_s[j] = k == want ? static_cast<double>(in.pose_time_us[k] - in.pose_time_us[c]) * 1e-6 : kNaN;
  }
}

// The 6 cameras of a keyframe in image_paths order: paths (nullopt when absent), intrinsics and
// extrinsics (NaN when absent).
struct Cameras {
  std::optional<std::string_view> paths[kNumCameras];
  double intrinsic[kIntrinsicWidth];
  double extrinsic[kExtrinsicWidth];
  bool all_present = true;
};
static_assert(kNumCameras == nusc::kNumCameras);

void FillCameras(const Database& db, const std::array<int32_t, nusc::kNumSlots>& slots, Cameras* out) {
  for (int i = 0; i < kNumCameras; ++i) {
    double* intrinsic = out->intrinsic + kIntrinsicValues * i;
    double* extrinsic = out->extrinsic + kExtrinsicValues * i;
    const int32_t sd = slots[1 + i];
    if (sd < 0) {
      out->all_present = false;
      out->paths[i].reset();
      std::fill(intrinsic, intrinsic + kIntrinsicValues, kNaN);
      std::fill(extrinsic, extrinsic + kExtrinsicValues, kNaN);
      continue;
    }
    const nusc::SampleData& d = db.sample_data[sd];
    out->paths[i] = d.filename;
    const nusc::CalibratedSensor& cs = db.calibrated_sensors[d.calibrated_sensor];
    for (int k = 0; k < kIntrinsicValues; ++k) intrinsic[k] = cs.has_intrinsic ? cs.intrinsic[k] : kNaN;
    const double e[kExtrinsicValues] = {cs.pose.translation[0], cs.pose.translation[1], cs.pose.translation[2],
                                        cs.pose.rotation[0],    cs.pose.rotation[1],    cs.pose.rotation[2],
                                        cs.pose.rotation[3]};
    std::copy(e, e + kExtrinsicValues, extrinsic);
  }
}

// Slices the selected scenes of one dataroot into the clips shard (and the JSONL records).
class Slicer {
 public:
  Slicer(const SliceOptions& o, const Database& db, SliceStats* stats, SampleTokenFilter* filter)
      : o_(o),
        db_(db),
        stats_(*stats),
        max_gap_us_(static_cast<int64_t>(std::llround(o.max_can_gap_s * 1e6))),
        filter_(filter) {}

  Status Open(Lap& lap);
  Status ReserveAgents(const std::vector<int32_t>& scene_ids);
  Status SliceScene(int32_t scene_id, CanPrefetcher* can_prefetch);
  Status Finish(Lap& lap);
 private:
  bool SkipsBlacklisted() const { return o_.exclude_can_blacklist || o_.ego_state == EgoStateMode::kCanBus; }
  std::string_view CategoryOf(const nusc::SampleAnnotation& ann) const;
  // Whether an annotation is an agent of its own keyframe (pose = that keyframe's ego pose).
  bool IsAgent(const nusc::SampleAnnotation& ann, const nusc::Frame& own_frame, double* dist) const;
  Status LoadScene(int32_t scene_id, CanPrefetcher* can_prefetch, SceneInputs* in, bool* used);
  void FindCandidates(const SceneInputs& in);
  // Sets *has to whether window c has an ego state (always, but in the keyframe protocol).
  Status EgoState(const SceneInputs& in, int c, Span span, Window* w, bool* has);
  Status WriteWindow(const SceneInputs& in, int c, Span span, const Window& w);
  void CollectAgents(const nusc::Pose& cur, int c, int future);
  bool Keyframes() const { return o_.protocol == SliceProtocol::kKeyframe; }
  // The fewest keyframes a scene needs for one window.
  int MinKeyframes() const { return Keyframes() ? 1 : kWindow; }
  // A scene of n keyframes has the windows c in [FirstWindow(), EndWindow(n)), each holding SpanOf(c, n).
  int FirstWindow() const { return Keyframes() ? 0 : kNumPast; }
  int EndWindow(int n) const { return Keyframes() ? n : n - kNumFuture; }
  Span SpanOf(int c, int n) const {
    return Keyframes() ? Span{std::min(kNumPast, c), std::min(kKeyframeHorizon, n - 1 - c)} : Span{};
  }
  void WarnHeadingJumps(const SceneInputs& in, const HeadingJumps& jumps, int64_t windows) const;
  // With --sample-tokens: whether window c is listed (and then remembered as found).
  bool Listed(const SceneInputs& in, int c);
  // Whether window c breaks the plausible bounds (then counted, and its token kept if among the first).
  bool Implausible(const SceneInputs& in, int c, const Window& w);

  const SliceOptions& o_;
  const Database& db_;
  SliceStats& stats_;
  const int64_t max_gap_us_;
  std::unique_ptr<ClipsWriter> writer_;
  std::vector<std::vector<Candidate>> candidates_;
  std::vector<ClipsAgent> agents_;  // of the window being written
  SampleTokenFilter* filter_;  // --sample-tokens; null: every window
};

bool Slicer::Implausible(const SceneInputs& in, int c, const Window& w) {
  std::string why = ImplausibleEgoState(w.ego.speed_mps, w.ego.accel_mps2[0], w.ego.accel_mps2[1], o_.plausible);
  if (why.empty()) why = ImplausibleStep(w.wp_past, w.wp_future, o_.plausible);
  if (why.empty()) return false;
  ++stats_.windows_implausible;
  if (stats_.implausible_examples.size() < 5) {
    stats_.implausible_examples.push_back(fmt::format("{}: {}", db_.samples[in.keyframes[c]].token, why));
  }
  return true;
}

bool Slicer::Listed(const SceneInputs& in, int c) {
  if (!filter_ || filter_->Keep(db_.samples[in.keyframes[c]].token)) return true;
  ++stats_.windows_not_listed;
  return false;
}

Status Slicer::Open(Lap& lap) {
  ClipsWriterOptions options;
  for (int c = 0; c < kNumOptionalColumns; ++c) {
    const auto column = static_cast<ClipsColumn>(c);
    if (column != ClipsColumn::kKeyframeValid || Keyframes()) options.columns.push_back(column);
  }
  NAVI_ASSIGN_OR_RETURN(shard::ShardMetadata meta, ClipsWriter::Metadata("nusc-slice"));
  meta.params_json = SliceParamsJson(o_);
  NAVI_ASSIGN_OR_RETURN(std::string tables_hash, HashTables(db_));
  meta.input_hashes = {{"dataroot_tables", tables_hash}};
  log::Debug("timing: table hashes in {}", lap());
  NAVI_ASSIGN_OR_RETURN(writer_, ClipsWriter::Open(o_.out_path, options, std::move(meta)));
  return Status::Ok();
}

std::string_view Slicer::CategoryOf(const nusc::SampleAnnotation& ann) const {
  if (ann.instance >= 0 && db_.instances[ann.instance].category >= 0) {
    return db_.categories[db_.instances[ann.instance].category].name;
  }
  return {};
}

bool Slicer::IsAgent(const nusc::SampleAnnotation& ann, const nusc::Frame& own_frame, double* dist) const {
  if (ann.visibility < o_.min_visibility) return false;
  const nusc::Vec3 own = nusc::ToFrame(own_frame, ann.translation);
  *dist = std::hypot(own[0], own[1]);
  return *dist <= o_.agent_radius_m;
}

// The agents column holds most of the shard (~5 M boxes on trainval train): its boxes and string
// bytes are counted first, so that its buffers are allocated once at their final size.
Status Slicer::ReserveAgents(const std::vector<int32_t>& scene_ids) {
  if (!o_.agents) return Status::Ok();
  int64_t boxes = 0, instance_bytes = 0, category_bytes = 0;
  std::vector<int64_t> count, ibytes, cbytes;
  for (int32_t scene_id : scene_ids) {
    if (SkipsBlacklisted() && nusc::IsCanBlacklisted(db_.scenes[scene_id].name)) continue;
    const std::vector<int32_t>& keyframes = db_.scene_samples[scene_id];
    const int n = static_cast<int>(keyframes.size());
    if (n < MinKeyframes()) continue;
    count.assign(n, 0), ibytes.assign(n, 0), cbytes.assign(n, 0);
    for (int k = 0; k < n; ++k) {
      const int32_t sd = db_.sample_slots[keyframes[k]][nusc::kLidarSlot];
      if (sd < 0) break;  // an error the slicing loop reports
      const nusc::Frame own_frame = nusc::MakeFrame(db_.ego_poses[db_.sample_data[sd].ego_pose].pose);
      for (int32_t a : db_.sample_annotations[keyframes[k]]) {
        const nusc::SampleAnnotation& ann = db_.annotations[a];
        double dist;
        if (!IsAgent(ann, own_frame, &dist)) continue;
        ++count[k];
        ibytes[k] += static_cast<int64_t>(ann.instance_token.size());
        cbytes[k] += static_cast<int64_t>(CategoryOf(ann).size());
      }
    }
    for (int c = FirstWindow(); c < EndWindow(n); ++c) {
      for (int f = 0; f <= SpanOf(c, n).future; ++f) {
        boxes += count[c + f], instance_bytes += ibytes[c + f], category_bytes += cbytes[c + f];
      }
    }
  }
  return writer_->ReserveAgents(boxes, instance_bytes, category_bytes);
}

// Fills `in` with the scene's keyframe poses and CAN bus messages; *used is false for a scene
// that is skipped (blacklisted or too short).
Status Slicer::LoadScene(int32_t scene_id, CanPrefetcher* can_prefetch, SceneInputs* in, bool* used) {
  *used = false;
  in->scene = &db_.scenes[scene_id];
  const std::string& name = in->scene->name;
  if (SkipsBlacklisted() && nusc::IsCanBlacklisted(name)) {
    ++stats_.scenes_blacklisted;
    return Status::Ok();
  }
  in->keyframes = db_.scene_samples[scene_id];
  const int n = static_cast<int>(in->keyframes.size());
  if (n < MinKeyframes()) {
    ++stats_.scenes_too_short;
    log::Debug("{}: {} keyframes, fewer than a window of {}: skipped", name, n, MinKeyframes());
    return Status::Ok();
  }
  for (int32_t s : in->keyframes) {
    const int32_t sd = db_.sample_slots[s][nusc::kLidarSlot];
    if (sd < 0) {
      return Status::InvalidData("{}: sample {} of {} has no LIDAR_TOP keyframe", db_.TablePath("sample_data"),
                                 db_.samples[s].token, name);
    }
    const nusc::EgoPose& ep = db_.ego_poses[db_.sample_data[sd].ego_pose];
    in->poses.push_back(ep.pose);
    in->pose_time_us.push_back(ep.timestamp);
  }
  if (o_.ego_state != EgoStateMode::kEgoPose) {
    auto prefetched = can_prefetch ? can_prefetch->Take(name) : std::nullopt;
    auto can = prefetched ? std::move(*prefetched) : nusc::LoadCanPoses(o_.dataroot, name);
    if (can.ok()) {
      in->can = std::move(can).value();
      in->can_path = nusc::CanPosePath(o_.dataroot, name);
    } else if (can.status().code() != StatusCode::kNotFound || o_.ego_state == EgoStateMode::kCanBus) {
      return can.status();
    }
  }
  ++stats_.scenes_used;
  *used = true;
  return Status::Ok();
}

void Slicer::FindCandidates(const SceneInputs& in) {
  if (!o_.agents) return;
  const int n = static_cast<int>(in.keyframes.size());
  candidates_.resize(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    std::vector<Candidate>& list = candidates_[k];
    list.clear();
    const nusc::Frame own_frame = nusc::MakeFrame(in.poses[k]);
    for (int32_t a : db_.sample_annotations[in.keyframes[k]]) {
      const nusc::SampleAnnotation& ann = db_.annotations[a];
      double dist;
      if (!IsAgent(ann, own_frame, &dist)) continue;
      list.push_back({dist, a, nusc::RotationMatrix(ann.rotation)});
    }
    std::stable_sort(list.begin(), list.end(), [](const Candidate& x, const Candidate& y) { return x.dist < y.dist; });
  }
}

Status Slicer::SliceScene(int32_t scene_id, CanPrefetcher* can_prefetch) {
  SceneInputs in;
  bool used = false;
  NAVI_RETURN_IF_ERROR(LoadScene(scene_id, can_prefetch, &in, &used));
  if (!used) return Status::Ok();
  FindCandidates(in);
  const HeadingJumps jumps = FindHeadingJumps(in.poses, o_.max_heading_step_rad);
  int64_t jump_windows = 0;
  const int n = static_cast<int>(in.keyframes.size());
  for (int c = FirstWindow(); c < EndWindow(n); ++c) {
    if (!Listed(in, c)) continue;
    const Span span = SpanOf(c, n);
    if (jumps.Spans(c, span)) {
      ++jump_windows;
      ++stats_.windows_heading_jump;
      if (o_.drop_heading_jumps) {
        ++stats_.windows_dropped;
        continue;
      }
    }
    Window w;
    FillWaypoints(in, c, span, &w);
    bool has_ego = true;
    NAVI_RETURN_IF_ERROR(EgoState(in, c, span, &w, &has_ego));
    if (!has_ego) {
      ++stats_.windows_no_ego_state;
      continue;
    }
    if (Implausible(in, c, w)) continue;
    NAVI_RETURN_IF_ERROR(WriteWindow(in, c, span, w));
    ++stats_.windows;
    if (Keyframes() && span.future < kKeyframeHorizon) ++stats_.windows_short_future;
    ++(w.from_can ? stats_.windows_can_bus : stats_.windows_ego_pose);
  }
  if (jump_windows > 0) WarnHeadingJumps(in, jumps, jump_windows);
  return Status::Ok();
}

// The CAN bus message nearest the keyframe when there is one close enough, else (auto mode)
// finite differences of the poses, which need two past keyframes.
Status Slicer::EgoState(const SceneInputs& in, int c, Span span, Window* w, bool* has) {
  if (!in.can.empty()) {
    const int64_t m = nusc::NearestMessage(in.can, in.pose_time_us[c]);
    const int64_t gap = std::llabs(in.can[m].utime - in.pose_time_us[c]);
    if (gap <= max_gap_us_) {
      w->ego = nusc::EgoStateFromCan(in.can[m]);
      w->from_can = true;
    } else if (o_.ego_state == EgoStateMode::kCanBus) {
      return Status::InvalidData("{}: no pose message within {} s of keyframe {} (t = {} us; nearest is {} s away)",
                                 in.can_path, o_.max_can_gap_s, db_.samples[in.keyframes[c]].token,
                                 in.pose_time_us[c], gap * 1e-6);
    } else {
      ++stats_.can_gap_fallbacks;
    }
  }
  *has = w->from_can || span.past >= 2;
  if (!w->from_can && *has) EgoStateFromPoses(in, c, w);
  return Status::Ok();
}

Status Slicer::WriteWindow(const SceneInputs& in, int c, Span span, const Window& w) {
  const nusc::Sample& sample = db_.samples[in.keyframes[c]];
  const nusc::Pose& cur = in.poses[c];
  const auto& slots = db_.sample_slots[in.keyframes[c]];
  const double pose7[kPoseWidth] = {cur.translation[0], cur.translation[1], cur.translation[2], cur.rotation[0],
                                    cur.rotation[1],    cur.rotation[2],    cur.rotation[3]};
  Cameras cameras;
  FillCameras(db_, slots, &cameras);
  CollectAgents(cur, c, span.future);

  ClipsRow row;
  row.token = sample.token;
  row.scene_name = in.scene->name;
  row.timestamp_us = sample.timestamp;
  row.wp_past = w.wp_past;
  row.wp_future = w.wp_future;
  row.speed_mps = w.ego.speed_mps;
  row.accel_mps2 = w.ego.accel_mps2;
  row.yaw_rate_rps = w.ego.yaw_rate_rps;
  row.ego_state_source = w.from_can ? "can_bus" : "ego_pose";
  row.scene_token = in.scene->token;
  if (in.scene->log >= 0) row.location = db_.logs[in.scene->log].location;
  row.ego_pose_world = pose7;
  row.lidar_path = db_.sample_data[slots[nusc::kLidarSlot]].filename;
  row.keyframe_time_s = w.keyframe_time_s;
  row.image_paths = cameras.paths;
  row.cam_intrinsic = cameras.intrinsic;
  row.cam_extrinsic = cameras.extrinsic;
  row.agents = agents_;
  row.keyframe_valid = w.valid;
  NAVI_RETURN_IF_ERROR(writer_->Append(row));
  stats_.agents += static_cast<int64_t>(agents_.size());
  return Status::Ok();
}

// The candidates of the current and future keyframes in the current ego frame, by frame, then
// distance.
void Slicer::CollectAgents(const nusc::Pose& cur, int c, int future) {
  agents_.clear();
  if (!o_.agents) return;
  const nusc::Frame cur_frame = nusc::MakeFrame(cur);
  for (int f = 0; f <= future; ++f) {
    for (const Candidate& cand : candidates_[c + f]) {
      const nusc::SampleAnnotation& ann = db_.annotations[cand.ann];
      const auto rel = nusc::Relative(cur_frame, ann.translation, cand.rotation);
      ClipsAgent a;
      a.frame = static_cast<int8_t>(f);
      a.instance_token = ann.instance_token;
      a.category = CategoryOf(ann);
      a.x = rel.x, a.y = rel.y, a.z = rel.z;
      a.width = ann.size[0], a.length = ann.size[1], a.height = ann.size[2];
      a.yaw = rel.yaw;
      a.visibility = static_cast<int8_t>(ann.visibility);
      agents_.push_back(a);
    }
  }
}

void Slicer::WarnHeadingJumps(const SceneInputs& in, const HeadingJumps& jumps, int64_t windows) const {
  const int k = jumps.worst_k;
  log::Warn("{}: the ego pose heading turns {:.2f} rad between keyframes {} and {} ({:.2f} s apart, {:.3f} m "
            "moved; {} step(s) over --max-heading-step {}): {} window(s) span it, {}",
            in.scene->name, std::abs(jumps.worst.yaw), db_.samples[in.keyframes[k]].token,
            db_.samples[in.keyframes[k + 1]].token, (in.pose_time_us[k + 1] - in.pose_time_us[k]) * 1e-6,
            std::hypot(jumps.worst.x, jumps.worst.y), jumps.before.back(), o_.max_heading_step_rad, windows,
            o_.drop_heading_jumps ? "left out" : "kept (--drop-heading-jumps leaves them out)");
}

Status Slicer::Finish(Lap& lap) {
  if (stats_.windows == 0) {
    return Status::InvalidData(
        "{}: no windows: every selected scene is shorter than {} keyframes or excluded, or its windows were left "
        "out ({} past the plausible bounds, {} across a heading jump, {} not in --sample-tokens)",
        db_.TablePath("scene"), kWindow, stats_.windows_implausible, stats_.windows_dropped, stats_.windows_not_listed);
  }
  log::Debug("timing: slicing (CAN bus, windows, agents, column building) in {}", lap());
  NAVI_RETURN_IF_ERROR(writer_->Finish());
  log::Debug("timing: shard written in {}", lap());
  return Status::Ok();
}

// Scenes: the split's / the list's that the dataroot has, else all, in name order.
Result<std::vector<int32_t>> SelectScenes(const SliceOptions& o, const Database& db, SliceStats* stats) {
  std::vector<int32_t> scene_ids;
  std::vector<std::string> wanted = o.scenes;
  if (!o.split.empty()) {
    NAVI_ASSIGN_OR_RETURN(wanted, nusc::SplitScenes(o.split));
  }
  if (wanted.empty()) {
    for (size_t i = 0; i < db.scenes.size(); ++i) scene_ids.push_back(static_cast<int32_t>(i));
  }
  for (const std::string& name : wanted) {
    const int32_t id = db.FindSceneByName(name);
    if (id < 0) {
      ++stats->scenes_missing;
      if (!o.scenes.empty()) return Status::NotFound("{}: no scene named {}", db.TablePath("scene"), name);
      continue;
    }
    scene_ids.push_back(id);
  }
  std::sort(scene_ids.begin(), scene_ids.end(),
            [&](int32_t a, int32_t b) { return db.scenes[a].name < db.scenes[b].name; });
  if (stats->scenes_missing > 0) {
    log::Warn("{} of the {} scenes of split {} are not in {}", stats->scenes_missing, wanted.size(), o.split,
              db.TablePath("scene"));
  }
  if (scene_ids.empty()) return Status::NotFound("{}: no scenes selected", db.TablePath("scene"));
  return scene_ids;
}

// The CAN bus files of these scenes, read meanwhile in the slicing order (by name); none in
// ego_pose mode.
std::unique_ptr<CanPrefetcher> StartCanPrefetch(const SliceOptions& o, std::vector<std::string> names) {
  if (o.ego_state == EgoStateMode::kEgoPose) return nullptr;
  const bool skip_blacklist = o.exclude_can_blacklist || o.ego_state == EgoStateMode::kCanBus;
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());
  std::erase_if(names, [&](const std::string& n) { return skip_blacklist && nusc::IsCanBlacklisted(n); });
  return std::make_unique<CanPrefetcher>(o.dataroot, std::move(names));
}


}  // namespace

Status RunSlice(const SliceOptions& o, SliceStats* stats_out) {
  NAVI_RETURN_IF_ERROR(o.Check());
  Lap lap;
  // With a split or a scene list, the CAN bus files are read while the tables load; without, the
  // scenes are known once they are loaded.
  std::unique_ptr<CanPrefetcher> can_prefetch;
  if (!o.split.empty()) {
    NAVI_ASSIGN_OR_RETURN(std::vector<std::string> names, nusc::SplitScenes(o.split));
    can_prefetch = StartCanPrefetch(o, std::move(names));
  } else if (!o.scenes.empty()) {
    can_prefetch = StartCanPrefetch(o, o.scenes);
  }
  nusc::LoadOptions load;
  load.annotations = o.agents;
  NAVI_ASSIGN_OR_RETURN(auto db, Database::Load(o.dataroot, o.version, load));
  log::Debug("timing: tables loaded and indexed in {}", lap());
  SliceStats stats;
  NAVI_ASSIGN_OR_RETURN(const std::vector<int32_t> scene_ids, SelectScenes(o, *db, &stats));
  if (!can_prefetch) {
    std::vector<std::string> names;
    for (int32_t id : scene_ids) names.push_back(db->scenes[id].name);
    can_prefetch = StartCanPrefetch(o, std::move(names));
  }

  std::optional<SampleTokenFilter> filter;
  if (!o.sample_tokens_path.empty()) {
    NAVI_ASSIGN_OR_RETURN(filter, SampleTokenFilter::Open(o.sample_tokens_path));
  }
  Slicer slicer(o, *db, &stats, filter ? &*filter : nullptr);
  NAVI_RETURN_IF_ERROR(slicer.Open(lap));
  NAVI_RETURN_IF_ERROR(slicer.ReserveAgents(scene_ids));
  Progress progress("slicing scenes", static_cast<int64_t>(scene_ids.size()), "scenes");
  for (int32_t scene_id : scene_ids) {
    progress.Add(1);
    NAVI_RETURN_IF_ERROR(slicer.SliceScene(scene_id, can_prefetch.get()));
  }
  NAVI_RETURN_IF_ERROR(slicer.Finish(lap));
  progress.Finish();
  if (filter) {
    filter->LogNotFound(kNumPast, kNumFuture);
    stats.tokens_listed = filter->listed();
    stats.tokens_not_windows = filter->not_found();
  }
  LogSliceSummary(o, stats);
  if (stats_out) *stats_out = stats;
  return Status::Ok();
}

}  // namespace navidrive::clip
