#include "synth/synth.h"

#include <cmath>
#include <filesystem>
#include <map>
#include <memory>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include "nusc/splits.h"
#include "synth/render.h"
#include "synth/scenario.h"
#include "synth/traffic_lights.h"
#include "util/file.h"
#include "util/json.h"
#include "util/logging.h"
#include "util/progress.h"

namespace navidrive::synth {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kLeadIn_s = 0.75;  // CAN messages and sweeps before the first keyframe
constexpr int kScenesPerLog = 4;

struct SensorSpec {
  const char* channel;
  const char* modality;
  double rate_hz;
  double x, y, z, yaw_deg;
  double fx_per_width;  // cameras only
  int64_t offset_us;    // keyframe capture offset from the sample timestamp
};

// Mounting positions and rates close to the nuScenes vehicles'.
constexpr SensorSpec kSensors[] = {
    {"LIDAR_TOP", "lidar", 20, 0.9437, 0.0, 1.8402, -90, 0, 0},
    {"CAM_FRONT", "camera", 12, 1.7008, 0.0159, 1.5110, 0, 0.79, 12000},
    {"CAM_FRONT_RIGHT", "camera", 12, 1.5508, -0.4934, 1.4958, -55, 0.79, 20000},
    {"CAM_BACK_RIGHT", "camera", 12, 1.0149, -0.4806, 1.5624, -110, 0.79, 45000},
    {"CAM_BACK", "camera", 12, 0.0283, 0.0034, 1.5797, 180, 0.50, 37000},
    {"CAM_BACK_LEFT", "camera", 12, 1.0357, 0.4841, 1.5910, 110, 0.79, 29000},
    {"CAM_FRONT_LEFT", "camera", 12, 1.5219, 0.4946, 1.5093, 55, 0.79, 4000},
    {"RADAR_FRONT", "radar", 13, 3.412, 0.0, 0.5, 0, 0, -21000},
    {"RADAR_FRONT_LEFT", "radar", 13, 2.422, 0.800, 0.78, 90, 0, -35000},
    {"RADAR_FRONT_RIGHT", "radar", 13, 2.422, -0.800, 0.77, -90, 0, -14000},
    {"RADAR_BACK_LEFT", "radar", 13, -0.562, 0.628, 0.53, 180, 0, -42000},
    {"RADAR_BACK_RIGHT", "radar", 13, -0.563, -0.630, 0.53, 180, 0, -28000},
};
constexpr int kNumSensors = static_cast<int>(std::size(kSensors));

constexpr const char* kCategories[] = {
    "human.pedestrian.adult", "human.pedestrian.child", "human.pedestrian.wheelchair", "human.pedestrian.stroller",
    "human.pedestrian.personal_mobility", "human.pedestrian.police_officer", "human.pedestrian.construction_worker",
    "animal", "vehicle.car", "vehicle.motorcycle", "vehicle.bicycle", "vehicle.bus.bendy", "vehicle.bus.rigid",
    "vehicle.truck", "vehicle.construction", "vehicle.emergency.ambulance", "vehicle.emergency.police",
    "vehicle.trailer", "movable_object.barrier", "movable_object.trafficcone", "movable_object.pushable_pullable",
    "movable_object.debris", "static_object.bicycle_rack"};
// Written to the category table only with --traffic-lights (tokens after kCategories').
constexpr const char* kLightCategories[] = {kRedLightCategory, kGreenLightCategory};
constexpr const char* kAttributes[] = {"vehicle.moving",      "vehicle.stopped",     "vehicle.parked",
                                       "cycle.with_rider",    "cycle.without_rider", "pedestrian.sitting_lying_down",
                                       "pedestrian.standing", "pedestrian.moving"};
constexpr const char* kLocations[] = {"boston-seaport", "singapore-onenorth", "singapore-queenstown",
                                      "singapore-hollandvillage"};

uint64_t Mix(uint64_t x) { return Rng::Mix(x); }

// 32 hex digits, like nuScenes tokens; a pure function of (seed, table, index).
class Tokens {
 public:
  explicit Tokens(uint64_t seed) : seed_(seed) {}
  std::string Make(uint64_t table, uint64_t index) const {
    const uint64_t a = Mix(seed_ * 0x9E3779B97F4A7C15ull + table * 0xD1B54A32D192ED03ull + index);
    return fmt::format("{:016x}{:016x}", a, Mix(a + 0x632BE59BD9B4E019ull));
  }

 private:
  uint64_t seed_;
};
enum TableId : uint64_t {
  kTScene = 1, kTSample, kTSampleData, kTEgoPose, kTCalib, kTSensor, kTLog, kTMap, kTInstance, kTAnnotation,
  kTCategory, kTAttribute
};

std::array<double, 4> YawQuat(double yaw) { return {std::cos(yaw / 2), 0, 0, std::sin(yaw / 2)}; }

// Rotation matrix -> unit quaternion (w, x, y, z).
std::array<double, 4> MatQuat(const std::array<std::array<double, 3>, 3>& m) {
  const double tr = m[0][0] + m[1][1] + m[2][2];
  std::array<double, 4> q{};
  if (tr > 0) {
    const double s = std::sqrt(tr + 1.0) * 2;
    q = {0.25 * s, (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s};
  } else if (m[0][0] > m[1][1] && m[0][0] > m[2][2]) {
    const double s = std::sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]) * 2;
    q = {(m[2][1] - m[1][2]) / s, 0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s};
  } else if (m[1][1] > m[2][2]) {
    const double s = std::sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]) * 2;
    q = {(m[0][2] - m[2][0]) / s, (m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s};
  } else {
    const double s = std::sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]) * 2;
    q = {(m[1][0] - m[0][1]) / s, (m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s};
  }
  if (q[0] < 0) {
    for (double& v : q) v = -v;
  }
  return q;
}

Camera MakeCamera(const SensorSpec& s, int width, int height) {
  const double yaw = s.yaw_deg * kPi / 180.0;
  Camera c;
  c.fx = c.fy = s.fx_per_width * width;
  c.cx = width / 2.0;
  c.cy = height / 2.0;
  c.position = {s.x, s.y, s.z};
  // Columns: camera x (right), y (down), z (forward) in the ego frame (x forward, y left, z up).
  const std::array<double, 3> xc{std::sin(yaw), -std::cos(yaw), 0}, yc{0, 0, -1}, zc{std::cos(yaw), std::sin(yaw), 0};
  for (int r = 0; r < 3; ++r) c.ego_from_camera[r] = {xc[r], yc[r], zc[r]};
  return c;
}

// A JSON array file written row by row through an AtomicFile, so tables of millions of rows never
// sit in memory whole.
class TableStream {
 public:
  static Result<std::unique_ptr<TableStream>> Open(const std::string& path) {
    auto t = std::unique_ptr<TableStream>(new TableStream());
    NAVI_ASSIGN_OR_RETURN(t->file_, AtomicFile::Create(path));
    t->buf_.append(std::string_view("[\n"));
    return t;
  }
  fmt::memory_buffer& Row() {
    if (rows_++ > 0) buf_.append(std::string_view(",\n"));
    return buf_;
  }
  Status MaybeFlush() {
    if (buf_.size() < (1 << 20)) return Status::Ok();
    NAVI_RETURN_IF_ERROR(file_->Write(buf_.data(), static_cast<int64_t>(buf_.size())));
    buf_.clear();
    return Status::Ok();
  }
  Status Close() {
    buf_.append(std::string_view("\n]\n"));
    NAVI_RETURN_IF_ERROR(file_->Write(buf_.data(), static_cast<int64_t>(buf_.size())));
    return file_->Commit();
  }
  int64_t rows() const { return rows_; }

 private:
  TableStream() = default;
  std::unique_ptr<AtomicFile> file_;
  fmt::memory_buffer buf_;
  int64_t rows_ = 0;
};

std::string Vec(const std::array<double, 3>& v) { return fmt::format("[{}, {}, {}]", v[0], v[1], v[2]); }
std::string Quat(const std::array<double, 4>& q) { return fmt::format("[{}, {}, {}, {}]", q[0], q[1], q[2], q[3]); }

int CategoryClass(const std::string& category) {
  if (category.rfind("static_object.traffic_light", 0) == 0) return 4;
  if (category.rfind("human", 0) == 0) return 1;
  if (category == "vehicle.bicycle") return 2;
  if (category.rfind("movable_object", 0) == 0) return 3;
  return 0;
}

int IndexOf(const char* const* list, size_t n, const std::string& name) {
  for (size_t i = 0; i < n; ++i) {
    if (name == list[i]) return static_cast<int>(i);
  }
  return -1;
}

struct Writer {
  const SynthOptions& o;
  std::string root;     // temp dataroot
  std::string version;
  bool images;
  Tokens tok;
  std::unique_ptr<TableStream> scene, sample, sample_data, ego_pose, instance, annotation;
  SynthStats stats;
  int64_t sample_data_counter = 0, instance_counter = 0, annotation_counter = 0;
  std::string light_rows{};  // traffic_lights.csv, one row per keyframe of a kTrafficLight scene

  std::string Token(uint64_t table, uint64_t index) const { return tok.Make(table, index); }
  std::string CalibToken(int log, int sensor) const { return Token(kTCalib, static_cast<uint64_t>(log) * 64 + sensor); }

  static std::string LogFile(int log, int64_t t0_us) {
    const std::time_t secs = static_cast<std::time_t>(t0_us / 1000000);
    std::tm tm{};
    gmtime_r(&secs, &tm);
    return fmt::format("{}-{:04d}-{:02d}-{:02d}-{:02d}-{:02d}-{:02d}{}", log % 4 == 0 ? "n008" : "n015",
                       tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec,
                       log % 4 == 0 ? "-0400" : "+0800");
  }

  // One scene being written: its simulated motion, keyframe times and tokens. `rng` is the scene's
  // own stream: the scenario, the keyframe jitter and the annotations draw from it in that order.
  struct SceneParts {
    Rng rng;
    Scenario sc;
    int log = 0;
    std::string logfile;
    int64_t t0_us = 0;
    std::vector<int64_t> key_us;
    std::vector<std::string> sample_tokens;

    double TimeS(int64_t t_us) const { return static_cast<double>(t_us - t0_us) * 1e-6; }
    EgoState EgoAtUs(int64_t t_us) const { return EgoAt(sc, TimeS(t_us)); }
    // Boxes of all agents at a time, for rendering.
    std::vector<Box> BoxesAt(int64_t t_us) const {
      std::vector<Box> boxes;
      for (const Agent& a : sc.agents) {
        if (!a.PresentAt(TimeS(t_us))) continue;
        const AgentState s = AgentAt(sc, a, TimeS(t_us));
        boxes.push_back({s.x, s.y, s.yaw, a.width_m, a.length_m, a.height_m, CategoryClass(a.category)});
      }
      return boxes;
    }
  };

  Status WriteScene(int index, const std::string& name, int log, const std::string& logfile, int64_t t0_us) {
    SceneParts p{Rng(Mix(o.seed * 1000003ull + static_cast<uint64_t>(index) + 17)), {}, log, logfile, t0_us, {}, {}};
    const auto kind = IsTrafficLightScene(o.seed, index, o.traffic_lights) ? ScenarioKind::kTrafficLight
                                                 : static_cast<ScenarioKind>((index + o.seed) % kNumScenarioKinds);
    const int n = o.samples_per_scene;
    ScenarioOptions so;
    so.duration_s = 2 * kLeadIn_s + 0.5 * (n - 1);
    so.num_agents = o.agents_per_scene;
    so.lead_in_s = kLeadIn_s;
    so.world_x = p.rng.Uniform(300, 2500);
    so.world_y = p.rng.Uniform(300, 2500);
    so.world_yaw = p.rng.Uniform(-kPi, kPi);
    p.sc = SimulateScenario(kind, so, p.rng);
    // Keyframes (LIDAR_TOP sweeps that start a sample), 2 Hz with a little jitter.
    p.key_us.resize(n);
    for (int k = 0; k < n; ++k) {
      p.key_us[k] = t0_us + static_cast<int64_t>((kLeadIn_s + 0.5 * k) * 1e6) + p.rng.Int(-3000, 3000);
    }
    p.sample_tokens.resize(n);
    for (int k = 0; k < n; ++k) p.sample_tokens[k] = Token(kTSample, static_cast<uint64_t>(stats.samples + k));

    NAVI_RETURN_IF_ERROR(WriteSceneAndSamples(index, name, p));
    for (int si = 0; si < kNumSensors; ++si) NAVI_RETURN_IF_ERROR(WriteSensor(si, p));
    NAVI_RETURN_IF_ERROR(WriteAnnotations(p));
    if (kind == ScenarioKind::kTrafficLight) {
      std::vector<double> key_t_s;
      for (int64_t t_us : p.key_us) key_t_s.push_back(p.TimeS(t_us));
      AppendTrafficLightRows(p.sc, name, p.sample_tokens, key_t_s, &light_rows);
    }
    if (o.can_bus) NAVI_RETURN_IF_ERROR(WriteCanBus(name, p.sc, t0_us));
    stats.samples += n;
    ++stats.scenes;
    return Status::Ok();
  }

  Status WriteSceneAndSamples(int index, const std::string& name, const SceneParts& p) {
    const int n = static_cast<int>(p.sample_tokens.size());
    const std::string scene_token = Token(kTScene, static_cast<uint64_t>(index));
    fmt::format_to(std::back_inserter(scene->Row()),
                   "{{\"token\": \"{}\", \"log_token\": \"{}\", \"nbr_samples\": {}, \"first_sample_token\": \"{}\", "
                   "\"last_sample_token\": \"{}\", \"name\": {}, \"description\": {}}}",
                   scene_token, Token(kTLog, static_cast<uint64_t>(p.log)), n, p.sample_tokens.front(),
                   p.sample_tokens.back(), JsonQuoted(name), JsonQuoted("synthetic: " + p.sc.description));
    for (int k = 0; k < n; ++k) {
      fmt::format_to(std::back_inserter(sample->Row()),
                     "{{\"token\": \"{}\", \"timestamp\": {}, \"prev\": \"{}\", \"next\": \"{}\", \"scene_token\": \"{}\"}}",
                     p.sample_tokens[k], p.key_us[k], k > 0 ? p.sample_tokens[k - 1] : "",
                     k + 1 < n ? p.sample_tokens[k + 1] : "", scene_token);
    }
    return sample->MaybeFlush();
  }

  struct SensorRow {
    int64_t t_us;
    int sample;  // index into this scene's samples
    bool key;
  };

  // A sensor's keyframes at the sample times (plus its capture offset) and, with sweeps, the
  // sweeps in between at its rate.
  std::vector<SensorRow> SensorRows(const SensorSpec& sensor, const std::vector<int64_t>& key_us) const {
    std::vector<SensorRow> rows;
    const int n = static_cast<int>(key_us.size());
    const int64_t period_us = static_cast<int64_t>(1e6 / sensor.rate_hz);
    for (int k = 0; k < n; ++k) {
      const int64_t tk = key_us[k] + sensor.offset_us;
      rows.push_back({tk, k, true});
      if (!o.sweeps || k + 1 == n) continue;
      const int64_t next = key_us[k + 1] + sensor.offset_us;
      for (int64_t t = tk + period_us; t < next - period_us / 2; t += period_us) rows.push_back({t, k + 1, false});
    }
    return rows;
  }

  // sample_data rows of one sensor, one ego_pose each, and the camera keyframes' images.
  Status WriteSensor(int si, const SceneParts& p) {
    const SensorSpec& sensor = kSensors[si];
    const bool camera = std::string_view(sensor.modality) == "camera";
    const std::vector<SensorRow> rows = SensorRows(sensor, p.key_us);
    std::vector<std::string> tokens(rows.size());
    for (size_t r = 0; r < rows.size(); ++r) tokens[r] = Token(kTSampleData, static_cast<uint64_t>(sample_data_counter + r));
    sample_data_counter += static_cast<int64_t>(rows.size());
    const Camera cam = camera ? MakeCamera(sensor, o.image_width, o.image_height) : Camera{};
    for (size_t r = 0; r < rows.size(); ++r) {
      const SensorRow& row = rows[r];
      const EgoState e = p.EgoAtUs(row.t_us);
      const std::string pose_token = Token(kTEgoPose, static_cast<uint64_t>(stats.ego_poses++));
      fmt::format_to(std::back_inserter(ego_pose->Row()),
                     "{{\"token\": \"{}\", \"timestamp\": {}, \"rotation\": {}, \"translation\": {}}}", pose_token,
                     row.t_us, Quat(YawQuat(e.yaw)), Vec({e.x, e.y, 0.0}));
      const char* ext = camera ? "jpg" : std::string_view(sensor.modality) == "lidar" ? "pcd.bin" : "pcd";
      const std::string filename = fmt::format("{}/{}/{}__{}__{}.{}", row.key ? "samples" : "sweeps", sensor.channel,
                                               p.logfile, sensor.channel, row.t_us, ext);
      fmt::format_to(std::back_inserter(sample_data->Row()),
                     "{{\"token\": \"{}\", \"sample_token\": \"{}\", \"ego_pose_token\": \"{}\", "
                     "\"calibrated_sensor_token\": \"{}\", \"timestamp\": {}, \"fileformat\": \"{}\", "
                     "\"is_key_frame\": {}, \"height\": {}, \"width\": {}, \"filename\": \"{}\", \"prev\": \"{}\", "
                     "\"next\": \"{}\"}}",
                     tokens[r], p.sample_tokens[row.sample], pose_token, CalibToken(p.log, si), row.t_us,
                     camera ? "jpg" : "pcd", row.key ? "true" : "false", camera ? o.image_height : 0,
                     camera ? o.image_width : 0, filename, r > 0 ? tokens[r - 1] : "",
                     r + 1 < rows.size() ? tokens[r + 1] : "");
      NAVI_RETURN_IF_ERROR(sample_data->MaybeFlush());
      NAVI_RETURN_IF_ERROR(ego_pose->MaybeFlush());
      if (camera && row.key && images) NAVI_RETURN_IF_ERROR(WriteImage(p, e, cam, row.t_us, filename));
    }
    stats.sample_data += static_cast<int64_t>(rows.size());
    return Status::Ok();
  }

  Status WriteImage(const SceneParts& p, const EgoState& e, const Camera& cam, int64_t t_us, const std::string& filename) {
    const cv::Mat img = RenderCamera(p.sc, e, cam, p.BoxesAt(t_us), o.image_width, o.image_height);
    std::vector<uchar> jpg;
    cv::imencode(".jpg", img, jpg, {cv::IMWRITE_JPEG_QUALITY, o.jpeg_quality});
    NAVI_RETURN_IF_ERROR(WriteFileAtomic(root + "/" + filename,
                                    std::string_view(reinterpret_cast<const char*>(jpg.data()), jpg.size())));
    ++stats.images;
    return Status::Ok();
  }

  struct Sighting {
    int sample;
    double distance;
  };

  // Per agent, the keyframes where it is near enough to the ego to be annotated.
  std::vector<std::vector<Sighting>> Sightings(const SceneParts& p) const {
    std::vector<std::vector<Sighting>> per_agent(p.sc.agents.size());
    for (size_t k = 0; k < p.key_us.size(); ++k) {
      const EgoState e = p.EgoAtUs(p.key_us[k]);
      for (size_t a = 0; a < p.sc.agents.size(); ++a) {
        if (!p.sc.agents[a].PresentAt(p.TimeS(p.key_us[k]))) continue;
        const AgentState s = AgentAt(p.sc, p.sc.agents[a], p.TimeS(p.key_us[k]));
        const double d = std::hypot(s.x - e.x, s.y - e.y);
        const int cls = CategoryClass(p.sc.agents[a].category);
        const double range = cls == 0 ? 55.0 : cls == 3 ? 35.0 : cls == 4 ? 80.0 : 45.0;
        if (d <= range) per_agent[a].push_back({static_cast<int>(k), d});
      }
    }
    return per_agent;
  }

  // Annotations: agents near the ego at each keyframe, linked per instance.
  Status WriteAnnotations(SceneParts& p) {
    const std::vector<std::vector<Sighting>> per_agent = Sightings(p);
    for (size_t a = 0; a < p.sc.agents.size(); ++a) {
      if (per_agent[a].empty()) continue;
      NAVI_RETURN_IF_ERROR(WriteInstance(p, p.sc.agents[a], per_agent[a]));
    }
    return instance->MaybeFlush();
  }

  Status WriteInstance(SceneParts& p, const Agent& agent, const std::vector<Sighting>& anns) {
    const std::string inst_token = Token(kTInstance, static_cast<uint64_t>(instance_counter++));
    std::vector<std::string> ann_tokens(anns.size());
    for (size_t j = 0; j < anns.size(); ++j) ann_tokens[j] = Token(kTAnnotation, static_cast<uint64_t>(annotation_counter++));
    int cat = IndexOf(kCategories, std::size(kCategories), agent.category);
    if (CategoryClass(agent.category) == 4) cat = static_cast<int>(std::size(kCategories)) + IndexOf(kLightCategories, 2, agent.category);
    fmt::format_to(std::back_inserter(instance->Row()),
                   "{{\"token\": \"{}\", \"category_token\": \"{}\", \"nbr_annotations\": {}, "
                   "\"first_annotation_token\": \"{}\", \"last_annotation_token\": \"{}\"}}",
                   inst_token, Token(kTCategory, static_cast<uint64_t>(cat)), anns.size(), ann_tokens.front(),
                   ann_tokens.back());
    const int attr = agent.attribute.empty() ? -1 : IndexOf(kAttributes, std::size(kAttributes), agent.attribute);
    for (size_t j = 0; j < anns.size(); ++j) {
      const AgentState s = AgentAt(p.sc, agent, p.TimeS(p.key_us[anns[j].sample]));
      const double d = anns[j].distance;
      // Far and small objects are seen less well; a lit signal head is seen.
      const int visibility = CategoryClass(agent.category) == 4 ? 4 : d < 20 ? (p.rng.Chance(0.85) ? 4 : 3) : d < 35 ? p.rng.Int(2, 4) : p.rng.Int(1, 3);
      const int lidar_pts = std::max(0, static_cast<int>(3000.0 * agent.width_m * agent.height_m / std::max(1.0, d * d)) -
                                            p.rng.Int(0, 2));
      fmt::format_to(std::back_inserter(annotation->Row()),
                     "{{\"token\": \"{}\", \"sample_token\": \"{}\", \"instance_token\": \"{}\", "
                     "\"visibility_token\": \"{}\", \"attribute_tokens\": [{}], \"translation\": {}, \"size\": {}, "
                     "\"rotation\": {}, \"prev\": \"{}\", \"next\": \"{}\", \"num_lidar_pts\": {}, "
                     "\"num_radar_pts\": {}}}",
                     ann_tokens[j], p.sample_tokens[anns[j].sample], inst_token, visibility,
                     attr < 0 ? "" : "\"" + Token(kTAttribute, static_cast<uint64_t>(attr)) + "\"",
                     Vec({s.x, s.y, agent.height_m / 2}), Vec({agent.width_m, agent.length_m, agent.height_m}),
                     Quat(YawQuat(s.yaw)), j > 0 ? ann_tokens[j - 1] : "", j + 1 < anns.size() ? ann_tokens[j + 1] : "",
                     lidar_pts, CategoryClass(agent.category) == 0 ? p.rng.Int(0, 6) : 0);
      NAVI_RETURN_IF_ERROR(annotation->MaybeFlush());
    }
    stats.annotations += static_cast<int64_t>(anns.size());
    ++stats.instances;
    return Status::Ok();
  }

  Status WriteCanBus(const std::string& name, const Scenario& sc, int64_t t0_us) {
    fmt::memory_buffer pose, monitor;
    pose.append(std::string_view("["));
    monitor.append(std::string_view("["));
    int n_monitor = 0;
    for (size_t i = 0; i < sc.ego.size(); ++i) {
      const EgoState& e = sc.ego[i];
      const int64_t utime = t0_us + static_cast<int64_t>(std::llround(e.t_s * 1e6));
      fmt::format_to(std::back_inserter(pose),
                     "{}{{\"accel\": [{}, {}, 9.80665], \"orientation\": {}, \"pos\": [{}, {}, 0.0], "
                     "\"rotation_rate\": [0.0, 0.0, {}], \"utime\": {}, \"vel\": [{}, 0.0, 0.0]}}",
                     i ? ", " : "", e.accel_mps2, e.speed_mps * e.yaw_rate_rps, Quat(YawQuat(e.yaw)), e.x, e.y,
                     e.yaw_rate_rps, utime, e.speed_mps);
      if (i % 25 == 0) {  // vehicle_monitor at 2 Hz
        const double wheel_rpm = e.speed_mps / (2 * kPi * 0.33) * 60;
        fmt::format_to(std::back_inserter(monitor),
                       "{}{{\"available_distance\": 200, \"battery_level\": 80, \"brake\": {}, \"brake_switch\": {}, "
                       "\"gear_position\": 7, \"left_signal\": {}, \"rear_left_rpm\": {:.1f}, \"rear_right_rpm\": "
                       "{:.1f}, \"right_signal\": {}, \"steering\": {:.1f}, \"steering_speed\": 0, \"throttle\": {}, "
                       "\"utime\": {}, \"vehicle_speed\": {:.2f}, \"yaw_rate\": {:.2f}}}",
                       n_monitor++ ? ", " : "", e.accel_mps2 < -0.3 ? static_cast<int>(-e.accel_mps2 * 10) : 0,
                       e.accel_mps2 < -0.3 ? 3 : 1, e.yaw_rate_rps > 0.1 ? 1 : 0, wheel_rpm, wheel_rpm,
                       e.yaw_rate_rps < -0.1 ? 1 : 0, e.yaw_rate_rps * 180 / kPi * 15,
                       e.accel_mps2 > 0.2 ? static_cast<int>(e.accel_mps2 * 40) : 0, utime, e.speed_mps * 3.6,
                       e.yaw_rate_rps * 180 / kPi);
      }
    }
    pose.append(std::string_view("]\n"));
    monitor.append(std::string_view("]\n"));
    stats.can_messages += static_cast<int64_t>(sc.ego.size());
    NAVI_RETURN_IF_ERROR(WriteFileAtomic(root + "/can_bus/" + name + "_pose.json", std::string_view(pose.data(), pose.size())));
    return WriteFileAtomic(root + "/can_bus/" + name + "_vehicle_monitor.json",
                           std::string_view(monitor.data(), monitor.size()));
  }

  // The tables that grow with the scenes stay open while every scene appends its rows.
  Status OpenSceneTables() {
    const std::string dir = root + "/" + version + "/";
    for (auto [ptr, table] : {std::pair{&scene, "scene"}, {&sample, "sample"}, {&sample_data, "sample_data"},
                              {&ego_pose, "ego_pose"}, {&instance, "instance"}, {&annotation, "sample_annotation"}}) {
      NAVI_ASSIGN_OR_RETURN(*ptr, TableStream::Open(dir + table + ".json"));
    }
    return Status::Ok();
  }

  // Scene i is the (i % kScenesPerLog)-th of log i / kScenesPerLog; log_t0 receives each log's
  // start time.
  Status WriteScenes(const std::vector<std::string>& names, std::vector<int64_t>* log_t0) {
    const int num_scenes = static_cast<int>(names.size());
    const int64_t base_us = 1531883530000000 + static_cast<int64_t>(o.seed % 1000) * 86400000000LL;
    Progress progress("nusc-synth", num_scenes, "scenes");
    for (int i = 0; i < num_scenes; ++i) {
      const int log = i / kScenesPerLog;
      // Logs a day apart; scenes of a log 40 s apart.
      const int64_t t0 = base_us + log * 86400000000LL + (i % kScenesPerLog) * 40000000LL;
      if (i % kScenesPerLog == 0) (*log_t0)[log] = t0;
      Status st = WriteScene(i, names[i], log, LogFile(log, (*log_t0)[log]), t0);
      if (!st.ok()) return st.WithContext(names[i]);
      progress.Add();
    }
    progress.Finish();
    return Status::Ok();
  }

  // Every table of the dataroot, one scene per name.
  Status WriteTables(const std::vector<std::string>& names) {
    NAVI_RETURN_IF_ERROR(OpenSceneTables());
    const int num_logs = (static_cast<int>(names.size()) + kScenesPerLog - 1) / kScenesPerLog;
    std::vector<int64_t> log_t0(num_logs);
    NAVI_RETURN_IF_ERROR(WriteScenes(names, &log_t0));
    for (auto* t : {&scene, &sample, &sample_data, &ego_pose, &instance, &annotation}) {
      NAVI_RETURN_IF_ERROR((*t)->Close());
    }
    return WriteStaticTables(num_logs, log_t0);
  }

  // One whole table: rows(t) appends its rows, then the file is committed.
  Status WriteTable(const std::string& table, const std::function<void(TableStream&)>& rows) {
    NAVI_ASSIGN_OR_RETURN(auto t, TableStream::Open(root + "/" + version + "/" + table + ".json"));
    rows(*t);
    return t->Close();
  }

  void SensorRows(TableStream& t) const {
    for (int s = 0; s < kNumSensors; ++s) {
      fmt::format_to(std::back_inserter(t.Row()), "{{\"token\": \"{}\", \"channel\": \"{}\", \"modality\": \"{}\"}}",
                     Token(kTSensor, static_cast<uint64_t>(s)), kSensors[s].channel, kSensors[s].modality);
    }
  }

  void CalibratedSensorRows(TableStream& t, int num_logs) const {
    for (int log = 0; log < num_logs; ++log) {
      Rng rng(Mix(o.seed + 7919ull * static_cast<uint64_t>(log)));
      for (int s = 0; s < kNumSensors; ++s) {
        const SensorSpec& spec = kSensors[s];
        // Each vehicle's calibration differs a little, as in the real logs.
        SensorSpec jittered = spec;
        jittered.x += rng.Uniform(-0.01, 0.01);
        jittered.y += rng.Uniform(-0.01, 0.01);
        jittered.yaw_deg += rng.Uniform(-0.3, 0.3);
        std::array<double, 4> q;
        std::string intrinsic = "[]";
        if (std::string_view(spec.modality) == "camera") {
          const Camera c = MakeCamera(jittered, o.image_width, o.image_height);
          q = MatQuat(c.ego_from_camera);
          intrinsic = fmt::format("[[{}, 0.0, {}], [0.0, {}, {}], [0.0, 0.0, 1.0]]", c.fx, c.cx, c.fy, c.cy);
        } else {
          q = YawQuat(jittered.yaw_deg * kPi / 180.0);
        }
        fmt::format_to(std::back_inserter(t.Row()),
                       "{{\"token\": \"{}\", \"sensor_token\": \"{}\", \"translation\": {}, \"rotation\": {}, "
                       "\"camera_intrinsic\": {}}}",
                       CalibToken(log, s), Token(kTSensor, static_cast<uint64_t>(s)),
                       Vec({jittered.x, jittered.y, spec.z}), Quat(q), intrinsic);
      }
    }
  }

  void LogRows(TableStream& t, const std::vector<int64_t>& log_t0) const {
    for (int log = 0; log < static_cast<int>(log_t0.size()); ++log) {
      const std::string logfile = LogFile(log, log_t0[log]);
      fmt::format_to(std::back_inserter(t.Row()),
                     "{{\"token\": \"{}\", \"logfile\": \"{}\", \"vehicle\": \"{}\", \"date_captured\": \"{}\", "
                     "\"location\": \"{}\"}}",
                     Token(kTLog, static_cast<uint64_t>(log)), logfile, logfile.substr(0, 4), logfile.substr(5, 10),
                     kLocations[log % 4]);
    }
  }

  // One map per location; log i drives in location i % 4.
  void MapRows(TableStream& t, int num_logs) const {
    for (int m = 0; m < 4; ++m) {
      std::string logs;
      for (int log = m; log < num_logs; log += 4) {
        logs += (logs.empty() ? "\"" : ", \"") + Token(kTLog, static_cast<uint64_t>(log)) + "\"";
      }
      fmt::format_to(std::back_inserter(t.Row()),
                     "{{\"category\": \"semantic_prior\", \"token\": \"{}\", \"filename\": \"maps/{}.png\", "
                     "\"log_tokens\": [{}]}}",
                     Token(kTMap, static_cast<uint64_t>(m)), Token(kTMap, static_cast<uint64_t>(m)), logs);
    }
  }

  // category and attribute: a token, a name and a made-up description per name.
  template <size_t N>
  void NameRows(TableStream& t, TableId table, const char* const (&names)[N], size_t first = 0) const {
    for (size_t i = first; i < first + N; ++i) {
      fmt::format_to(std::back_inserter(t.Row()), "{{\"token\": \"{}\", \"name\": \"{}\", \"description\": \"{}\"}}",
                     Token(table, i), names[i - first], std::string("synthetic ") + names[i - first]);
    }
  }

  static void VisibilityRows(TableStream& t) {
    static const char* kLevels[] = {"v0-40", "v40-60", "v60-80", "v80-100"};
    for (int v = 0; v < 4; ++v) {
      fmt::format_to(std::back_inserter(t.Row()),
                     "{{\"description\": \"visibility of whole object is {}%\", \"token\": \"{}\", \"level\": \"{}\"}}",
                     kLevels[v] + 1, v + 1, kLevels[v]);
    }
  }

  // The tables that do not grow with the scenes: sensors, calibrations and logs (per log), maps,
  // categories, attributes and visibility levels.
  Status WriteStaticTables(int num_logs, const std::vector<int64_t>& log_t0) {
    NAVI_RETURN_IF_ERROR(WriteTable("sensor", [&](TableStream& t) { SensorRows(t); }));
    NAVI_RETURN_IF_ERROR(WriteTable("calibrated_sensor", [&](TableStream& t) { CalibratedSensorRows(t, num_logs); }));
    NAVI_RETURN_IF_ERROR(WriteTable("log", [&](TableStream& t) { LogRows(t, log_t0); }));
    NAVI_RETURN_IF_ERROR(WriteTable("map", [&](TableStream& t) { MapRows(t, num_logs); }));
    NAVI_RETURN_IF_ERROR(WriteTable("category", [&](TableStream& t) {
      NameRows(t, kTCategory, kCategories);
      if (o.traffic_lights > 0) NameRows(t, kTCategory, kLightCategories, std::size(kCategories));
    }));
    if (o.traffic_lights > 0) {
      NAVI_RETURN_IF_ERROR(WriteFileAtomic(root + "/traffic_lights.csv",
                                           kTrafficLightsCsvHeader + light_rows));
    }
    NAVI_RETURN_IF_ERROR(WriteTable("attribute", [&](TableStream& t) { NameRows(t, kTAttribute, kAttributes); }));
    return WriteTable("visibility", VisibilityRows);
  }
};

// The preset's official scene names in sorted order, then made-up ones: num_scenes of them (-1:
// the preset's count).
Result<std::vector<std::string>> SceneNames(bool trainval, int num_scenes) {
  std::vector<std::string> names;
  for (const char* split : trainval ? std::vector<const char*>{"train", "val"} : std::vector<const char*>{"mini_train", "mini_val"}) {
    NAVI_ASSIGN_OR_RETURN(auto part, nusc::SplitScenes(split));
    names.insert(names.end(), part.begin(), part.end());
  }
  std::sort(names.begin(), names.end());
  if (num_scenes < 0) num_scenes = static_cast<int>(names.size());
  for (int extra = 0; static_cast<int>(names.size()) < num_scenes; ++extra) names.push_back(nusc::SceneName(2000 + extra));
  names.resize(num_scenes);
  return names;
}

// --out may be replaced only with --overwrite (the replacement itself is util's AtomicDirectory:
// written under a temp name, exchanged with the old dataroot in one step).
Status CheckOutDir(const SynthOptions& o) {
  std::error_code ec;
  if (std::filesystem::exists(o.out_dir, ec) && !o.overwrite) {
    return Status::InvalidArgument("{}: already exists (pass --overwrite to replace it)", o.out_dir);
  }
  return Status::Ok();
}

// The dataroot's folders: the tables', can_bus and, with images, the cameras'.
Status CreateFolders(const std::string& root, const std::string& version, bool images) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(root + "/" + version, ec);
  if (ec) return Status::IOError("{}: cannot create: {}", root, ec.message());
  fs::create_directories(root + "/can_bus", ec);
  for (const SensorSpec& s : kSensors) {
    if (std::string_view(s.modality) == "camera" && images) fs::create_directories(root + "/samples/" + s.channel, ec);
  }
  return Status::Ok();
}

}  // namespace

Status SynthOptions::Check() const {
  if (out_dir.empty()) return Status::InvalidArgument("--out is required");
  if (preset != "mini" && preset != "trainval") return Status::InvalidArgument("--preset must be mini or trainval");
  if (num_scenes == 0 || num_scenes < -1 || num_scenes > 100000) return Status::InvalidArgument("--scenes must be 1..100000");
  if (samples_per_scene < 17 || samples_per_scene > 400) {
    return Status::InvalidArgument("--samples-per-scene must be 17..400 (a clip needs 17 keyframes)");
  }
  if (agents_per_scene < -1 || agents_per_scene > 500) return Status::InvalidArgument("--agents must be 0..500");
  if (image_width < 32 || image_height < 32 || image_width > 4000 || image_height > 4000) {
    return Status::InvalidArgument("--image-size must be within 32..4000 pixels");
  }
  if (jpeg_quality < 1 || jpeg_quality > 100) return Status::InvalidArgument("--jpeg-quality must be 1..100");
  if (!(traffic_lights >= 0 && traffic_lights <= 1)) {
    return Status::InvalidArgument("--traffic-lights must be a share in 0..1, not {}", traffic_lights);
  }
  return Status::Ok();
}

Status RunSynth(const SynthOptions& options, SynthStats* stats_out) {
  NAVI_RETURN_IF_ERROR(options.Check());
  SynthOptions o = options;
  const bool trainval = o.preset == "trainval";
  if (o.agents_per_scene < 0) o.agents_per_scene = trainval ? 76 : 14;
  NAVI_ASSIGN_OR_RETURN(const std::vector<std::string> names, SceneNames(trainval, o.num_scenes));
  NAVI_RETURN_IF_ERROR(CheckOutDir(o));
  NAVI_ASSIGN_OR_RETURN(const std::unique_ptr<AtomicDirectory> dir, AtomicDirectory::Create(o.out_dir));
  const std::string& tmp = dir->path();

  Writer w{o, tmp, trainval ? "v1.0-trainval" : "v1.0-mini", o.images < 0 ? !trainval : o.images == 1, Tokens(o.seed),
           {}, {}, {}, {}, {}, {}, {}};
  w.stats.version = w.version;
  NAVI_RETURN_IF_ERROR(CreateFolders(tmp, w.version, w.images));
  NAVI_RETURN_IF_ERROR(w.WriteTables(names));
  // An earlier dataroot is exchanged with the new one whole: a kill at any moment leaves one or
  // the other (removing the old one first lost it, and a kill during the removal left a part).
  NAVI_RETURN_IF_ERROR(dir->Commit());
  log::Info("{}: {} {} scenes, {} samples, {} sample_data, {} annotations of {} instances, {} images, {} CAN messages",
            o.out_dir, w.version, w.stats.scenes, w.stats.samples, w.stats.sample_data, w.stats.annotations,
            w.stats.instances, w.stats.images, w.stats.can_messages);
  if (stats_out) *stats_out = w.stats;
  return Status::Ok();
}

}  // namespace navidrive::synth
