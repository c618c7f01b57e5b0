#include "nusc/tables.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <thread>
#include <cstring>
#include <ctime>

#include "nusc/json.h"
#include "util/logging.h"

namespace navidrive::nusc {
namespace {

using json::Where;

int ParseVisibility(std::string_view token) {
  int v = 0;
  for (char c : token) {
    if (c < '0' || c > '9') return 0;
    v = v * 10 + (c - '0');
  }
  return v;
}

// CPU time of the calling thread: the -v breakdown stays readable on a busy machine.
double ThreadCpuSeconds() {
  timespec ts{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

namespace internal {

// Reads `table` if present; `required` tables that are absent are an error.
class TableReader {
 public:
  TableReader(std::string dir) : dir_(std::move(dir)) {}

  // *present is false when the optional table file does not exist.
  Status Read(std::string_view table, bool required, bool* present,
              const std::function<Status(int64_t, json::Object&, const std::string&)>& fn) {
    const std::string path = dir_ + "/" + std::string(table) + ".json";
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) {
      if (required) return Status::NotFound("{}: required nuScenes table is missing", path);
      // Not an error (trajectory-only dataroots have no annotations), but never silent: what the
      // clips would take from it (agent boxes, the location, ...) is absent.
      log::Warn("{}: optional nuScenes table not found; what it holds is left out of the clips", path);
      if (present) *present = false;
      return Status::Ok();
    }
    if (present) *present = true;
    const auto start = std::chrono::steady_clock::now();
    const double cpu_start = ThreadCpuSeconds();
    int64_t rows = 0;
    std::string hash;
    NAVI_RETURN_IF_ERROR(json::ForEachObjectInFile(path, &parser_, [&](int64_t row, json::Object& object) {
      ++rows;
      return fn(row, object, path);
    }, &hash, kChunkBytes));
    hashes_[std::string(table)] = std::move(hash);
    log::Debug("{}: {} rows in {:.2f} s ({:.2f} s CPU)", path, rows,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
               ThreadCpuSeconds() - cpu_start);
    return Status::Ok();
  }

 std::map<std::string, std::string> TakeHashes() { return std::move(hashes_); }

  // The table file's size (0 when absent), to reserve row vectors: reserving more than is used
  // costs address space only, while growing by doubling copies and faults in twice the memory.
  size_t FileBytes(std::string_view table) const {
    std::error_code ec;
    const auto n = std::filesystem::file_size(dir_ + "/" + std::string(table) + ".json", ec);
    return ec ? 0 : static_cast<size_t>(n);
  }

 private:
  // Small enough that the text and simdjson's index of it (~5x) stay modest, large enough that
  // per-chunk costs vanish.
  static constexpr size_t kChunkBytes = size_t{2} << 20;
  std::string dir_;
  simdjson::ondemand::parser parser_;
  std::map<std::string, std::string> hashes_;
};

}  // namespace internal

namespace {

using internal::TableReader;

using RawKey = simdjson::ondemand::raw_json_string;

// Iterates the fields of one row: fn(key, value, where&), where fn names the field it takes in
// where.field (a literal) before reading it. Keys are compared unescaped (Is()), as every
// nuScenes key is plain ASCII; a key spelled with escapes is treated as unknown.
template <typename Fn>
Status ForEachField(json::Object& object, Where& where, Fn&& fn) {
  for (auto field_result : object) {
    simdjson::ondemand::field field;
    if (auto e = std::move(field_result).get(field)) return json::ErrorAt(where, e);
    where.field = {};
    NAVI_RETURN_IF_ERROR(fn(field.key(), field.value(), where));
  }
  where.field = {};
  return Status::Ok();
}

inline bool Is(const RawKey& key, const char* name, Where& where) {
  if (!key.unsafe_is_equal(name)) return false;
  where.field = name;
  return true;
}

// A string value as a view: into the input text when it has no escapes (valid while the row is
// being read), else simdjson's unescaped copy (valid until the parser's next document).
Status StrView(json::Value& v, const Where& w, std::string_view* out) {
  const std::string_view raw = v.raw_json_token();
  if (raw.size() >= 2 && raw[0] == '"') {
    const size_t close = raw.find_last_of('"');
    if (close > 0) {
      const std::string_view body = raw.substr(1, close - 1);
      if (body.find('\\') == std::string_view::npos) {
        *out = body;
        return Status::Ok();
      }
    }
  }
  return json::GetString(v, w, out);
}

Status Str(json::Value& v, const Where& w, std::string* out) {
  std::string_view s;
  NAVI_RETURN_IF_ERROR(StrView(v, w, &s));
  out->assign(s);
  return Status::Ok();
}

Status ReadPose(const RawKey& key, json::Value& v, Where& w, Pose* pose, bool* handled) {
  *handled = true;
  if (Is(key, "translation", w)) return json::GetDoubles(v, w, pose->translation.data(), 3);
  if (Is(key, "rotation", w)) return json::GetDoubles(v, w, pose->rotation.data(), 4);
  *handled = false;
  return Status::Ok();
}

Status Missing(const std::string& path, int64_t row, std::string_view token, const char* field) {
  return Status::InvalidData("{}: row {} (token {}): missing field '{}'", path, row, token, field);
}

// A pose the geometry cannot use, named by its table row and token.
Status CheckRowPose(const std::string& path, int64_t row, std::string_view token, const Pose& pose) {
  const Status st = CheckPose(pose.translation, pose.rotation);
  if (st.ok()) return st;
  return Status::InvalidData("{}: row {} (token {}): {}", path, row, token, st.message());
}

// The tokens are random hex: a multiply-xorshift over 8-byte words spreads them well.
uint64_t HashToken(std::string_view s) {
  uint64_t h = 0x9E3779B97F4A7C15ull ^ (s.size() * 0xC2B2AE3D27D4EB4Full);
  size_t i = 0;
  for (; i + 8 <= s.size(); i += 8) {
    uint64_t w;
    std::memcpy(&w, s.data() + i, 8);
    h = (h ^ w) * 0xFF51AFD7ED558CCDull;
    h ^= h >> 32;
  }
  if (i < s.size()) {
    uint64_t w = 0;
    std::memcpy(&w, s.data() + i, s.size() - i);
    h = (h ^ w) * 0xFF51AFD7ED558CCDull;
  }
  h ^= h >> 33;
  h *= 0xC4CEB9FE1A85EC53ull;
  h ^= h >> 29;
  return h;
}

// A set of 64-bit token hashes (no keys): a membership test that may say yes for a token that is
// not in it (one chance in ~2^64 / n), for filters whose false positives are harmless.
class HashFilter {
 public:
  explicit HashFilter(size_t n) {
    size_t cap = 16;
    while (cap < 2 * n) cap *= 2;
    slots_.assign(cap, 0);
  }
  void Insert(std::string_view key) {
    const uint64_t h = NonZero(HashToken(key));
    const size_t mask = slots_.size() - 1;
    for (size_t i = h & mask;; i = (i + 1) & mask) {
      if (slots_[i] == h) return;
      if (slots_[i] == 0) {
        slots_[i] = h;
        return;
      }
    }
  }
  bool MayContain(std::string_view key) const {
    const uint64_t h = NonZero(HashToken(key));
    const size_t mask = slots_.size() - 1;
    for (size_t i = h & mask;; i = (i + 1) & mask) {
      if (slots_[i] == h) return true;
      if (slots_[i] == 0) return false;
    }
  }

 private:
  static uint64_t NonZero(uint64_t h) { return h == 0 ? 1 : h; }
  std::vector<uint64_t> slots_;
};

}  // namespace

int ChannelSlot(std::string_view channel) {
  if (channel == "LIDAR_TOP") return kLidarSlot;
  for (int i = 0; i < kNumCameras; ++i)
    if (kCameraChannels[i] == channel) return 1 + i;
  return -1;
}

std::string Database::TablePath(std::string_view table) const {
  return dataroot_ + "/" + version_ + "/" + std::string(table) + ".json";
}

std::string_view StringArena::Add(std::string_view s) {
  if (s.empty()) return {};
  if (s.size() > left_) {
    const size_t block = std::max<size_t>(size_t{4} << 20, s.size());
    blocks_.push_back(std::unique_ptr<char[]>(new char[block]));  // not zeroed: every byte handed out is written
    next_ = blocks_.back().get();
    left_ = block;
  }
  std::memcpy(next_, s.data(), s.size());
  const std::string_view out(next_, s.size());
  next_ += s.size();
  left_ -= s.size();
  return out;
}

void TokenIndex::Reserve(size_t n) {
  size_t cap = 16;
  while (cap < 2 * n) cap *= 2;
  if (cap <= slots_.size()) return;
  std::vector<Slot> old = std::move(slots_);
  slots_.assign(cap, Slot{});
  size_ = 0;
  for (const Slot& s : old)
    if (s.value >= 0) Insert(s.key, s.value);
}

void TokenIndex::Grow() { Reserve(std::max<size_t>(16, slots_.size())); }

bool TokenIndex::Insert(std::string_view key, int32_t value) {
  if (2 * (size_ + 1) > slots_.size()) Grow();
  const uint64_t h = HashToken(key);
  const size_t mask = slots_.size() - 1;
  for (size_t i = h & mask;; i = (i + 1) & mask) {
    Slot& s = slots_[i];
    if (s.value < 0) {
      s = Slot{h, key, value};
      ++size_;
      return true;
    }
    if (s.hash == h && s.key == key) return false;
  }
}

int32_t TokenIndex::Find(std::string_view key) const {
  if (slots_.empty()) return -1;
  const uint64_t h = HashToken(key);
  const size_t mask = slots_.size() - 1;
  for (size_t i = h & mask;; i = (i + 1) & mask) {
    const Slot& s = slots_[i];
    if (s.value < 0) return -1;
    if (s.hash == h && s.key == key) return s.value;
  }
}

namespace {

Status ReadSampleAnnotations(TableReader& reader, StringArena& strings, std::vector<SampleAnnotation>* out,
                             bool* present) {
  // Rows are ~500 bytes in nuScenes (and nusc-synth).
  out->reserve(reader.FileBytes("sample_annotation") / 384);
  return reader.Read("sample_annotation", false, present, [&](int64_t row, json::Object& o, const std::string& path) {
    SampleAnnotation a;
    Where where{&path, row, {}, {}};
    NAVI_RETURN_IF_ERROR(ForEachField(o, where, [&](const RawKey& k, json::Value& v, Where& w) -> Status {
      if (Is(k, "token", w)) return StrView(v, w, &a.token);
      if (Is(k, "sample_token", w)) return StrView(v, w, &a.sample_token);
      if (Is(k, "instance_token", w)) return StrView(v, w, &a.instance_token);
      if (Is(k, "visibility_token", w)) {
        std::string_view s;
        NAVI_RETURN_IF_ERROR(StrView(v, w, &s));
        a.visibility = ParseVisibility(s);
        return Status::Ok();
      }
      if (Is(k, "translation", w)) return json::GetDoubles(v, w, a.translation.data(), 3);
      if (Is(k, "size", w)) return json::GetDoubles(v, w, a.size.data(), 3);
      if (Is(k, "rotation", w)) return json::GetDoubles(v, w, a.rotation.data(), 4);
      return Status::Ok();
    }));
    if (a.token.empty()) return Missing(path, row, "", "token");
    NAVI_RETURN_IF_ERROR(CheckRowPose(path, row, a.token, Pose{a.translation, a.rotation}));
    a.token = strings.Add(a.token);
    a.sample_token = strings.Add(a.sample_token);
    a.instance_token = strings.Add(a.instance_token);
    out->push_back(a);
    return Status::Ok();
  });
}

Status ReadInstances(TableReader& reader, StringArena& strings, std::vector<Instance>* out) {
  out->reserve(reader.FileBytes("instance") / 128);
  return reader.Read("instance", false, nullptr, [&](int64_t row, json::Object& o, const std::string& path) {
    Instance i;
    Where where{&path, row, {}, {}};
    NAVI_RETURN_IF_ERROR(ForEachField(o, where, [&](const RawKey& k, json::Value& v, Where& w) -> Status {
      if (Is(k, "token", w)) return StrView(v, w, &i.token);
      if (Is(k, "category_token", w)) return StrView(v, w, &i.category_token);
      return Status::Ok();
    }));
    i.token = strings.Add(i.token);
    i.category_token = strings.Add(i.category_token);
    out->push_back(i);
    return Status::Ok();
  });
}

Status ReadCategories(TableReader& reader, std::vector<Category>* out) {
  return reader.Read("category", false, nullptr, [&](int64_t row, json::Object& o, const std::string& path) {
    Category c;
    Where where{&path, row, {}, {}};
    NAVI_RETURN_IF_ERROR(ForEachField(o, where, [&](const RawKey& k, json::Value& v, Where& w) -> Status {
      if (Is(k, "token", w)) return Str(v, w, &c.token);
      if (Is(k, "name", w)) return Str(v, w, &c.name);
      return Status::Ok();
    }));
    out->push_back(std::move(c));
    return Status::Ok();
  });
}

Status ReadScenes(TableReader& reader, std::vector<Scene>* out) {
  return reader.Read("scene", true, nullptr, [&](int64_t row, json::Object& o, const std::string& path) {
    Scene s;
    Where where{&path, row, {}, {}};
    NAVI_RETURN_IF_ERROR(ForEachField(o, where, [&](const RawKey& k, json::Value& v, Where& w) -> Status {
      if (Is(k, "token", w)) return Str(v, w, &s.token);
      if (Is(k, "name", w)) return Str(v, w, &s.name);
      if (Is(k, "description", w)) return Str(v, w, &s.description);
      if (Is(k, "log_token", w)) return Str(v, w, &s.log_token);
      if (Is(k, "first_sample_token", w)) return Str(v, w, &s.first_sample_token);
      if (Is(k, "last_sample_token", w)) return Str(v, w, &s.last_sample_token);
      if (Is(k, "nbr_samples", w)) {
        int64_t n;
        NAVI_RETURN_IF_ERROR(json::GetInt64(v, w, &n));
        s.nbr_samples = static_cast<int>(n);
      }
      return Status::Ok();
    }));
    if (s.token.empty()) return Missing(path, row, "", "token");
    if (s.name.empty()) return Missing(path, row, s.token, "name");
    out->push_back(std::move(s));
    return Status::Ok();
  });
}

Status ReadSamples(TableReader& reader, StringArena& strings, std::vector<Sample>* out) {
  out->reserve(reader.FileBytes("sample") / 128);
  return reader.Read("sample", true, nullptr, [&](int64_t row, json::Object& o, const std::string& path) {
    Sample s;
    bool has_ts = false;
    Where where{&path, row, {}, {}};
    NAVI_RETURN_IF_ERROR(ForEachField(o, where, [&](const RawKey& k, json::Value& v, Where& w) -> Status {
      if (Is(k, "token", w)) return StrView(v, w, &s.token);
      if (Is(k, "scene_token", w)) return StrView(v, w, &s.scene_token);
      if (Is(k, "prev", w)) return StrView(v, w, &s.prev);
      if (Is(k, "next", w)) return StrView(v, w, &s.next);
      if (Is(k, "timestamp", w)) {
        has_ts = true;
        return json::GetInt64(v, w, &s.timestamp);
      }
      return Status::Ok();
    }));
    if (s.token.empty()) return Missing(path, row, "", "token");
    if (s.scene_token.empty()) return Missing(path, row, s.token, "scene_token");
    if (!has_ts) return Missing(path, row, s.token, "timestamp");
    s.token = strings.Add(s.token);
    s.scene_token = strings.Add(s.scene_token);
    s.prev = strings.Add(s.prev);
    s.next = strings.Add(s.next);
    out->push_back(s);
    return Status::Ok();
  });
}

Status ReadSensors(TableReader& reader, std::vector<Sensor>* out) {
  return reader.Read("sensor", true, nullptr, [&](int64_t row, json::Object& o, const std::string& path) {
    Sensor s;
    Where where{&path, row, {}, {}};
    NAVI_RETURN_IF_ERROR(ForEachField(o, where, [&](const RawKey& k, json::Value& v, Where& w) -> Status {
      if (Is(k, "token", w)) return Str(v, w, &s.token);
      if (Is(k, "channel", w)) return Str(v, w, &s.channel);
      if (Is(k, "modality", w)) return Str(v, w, &s.modality);
      return Status::Ok();
    }));
    if (s.token.empty()) return Missing(path, row, "", "token");
    out->push_back(std::move(s));
    return Status::Ok();
  });
}

// camera_intrinsic: [] for non-cameras, else 3 rows of 3.
Status ReadIntrinsic(json::Value& v, Where& w, CalibratedSensor* c) {
  simdjson::ondemand::array rows;
  if (auto e = v.get_array().get(rows)) return json::ErrorAt(w, e);
  int r = 0;
  for (auto row_value : rows) {
    json::Value rv;
    if (auto e = std::move(row_value).get(rv)) return json::ErrorAt(w, e);
    if (r >= 3) return json::ErrorAt(w, "expected a 3x3 matrix");
    NAVI_RETURN_IF_ERROR(json::GetDoubles(rv, w, c->intrinsic.data() + 3 * r, 3));
    ++r;
  }
  if (r != 0 && r != 3) return json::ErrorAt(w, "expected a 3x3 matrix");
  c->has_intrinsic = r == 3;
  return Status::Ok();
}

Status ReadCalibratedSensors(TableReader& reader, std::vector<CalibratedSensor>* out) {
  return reader.Read("calibrated_sensor", true, nullptr, [&](int64_t row, json::Object& o, const std::string& path) {
    CalibratedSensor c;
    Where where{&path, row, {}, {}};
    NAVI_RETURN_IF_ERROR(ForEachField(o, where, [&](const RawKey& k, json::Value& v, Where& w) -> Status {
      bool handled;
      NAVI_RETURN_IF_ERROR(ReadPose(k, v, w, &c.pose, &handled));
      if (handled) return Status::Ok();
      if (Is(k, "token", w)) return Str(v, w, &c.token);
      if (Is(k, "sensor_token", w)) return Str(v, w, &c.sensor_token);
      if (Is(k, "camera_intrinsic", w)) return ReadIntrinsic(v, w, &c);
      return Status::Ok();
    }));
    if (c.token.empty()) return Missing(path, row, "", "token");
    NAVI_RETURN_IF_ERROR(CheckRowPose(path, row, c.token, c.pose));
    out->push_back(std::move(c));
    return Status::Ok();
  });
}

Status ReadSampleData(TableReader& reader, StringArena& strings, bool keyframes_only, std::vector<SampleData>* out) {
  // Keyframes are ~1/6 of the rows, which are ~500 bytes.
  if (keyframes_only) out->reserve(reader.FileBytes("sample_data") / 2048);
  return reader.Read("sample_data", true, nullptr, [&](int64_t row, json::Object& o, const std::string& path) {
    // Fields as views first: sweeps are dropped without copying their strings, and once a row is
    // known to be a sweep its remaining strings are not even looked at.
    SampleData d;
    bool seen_key = false;
    Where where{&path, row, {}, {}};
    NAVI_RETURN_IF_ERROR(ForEachField(o, where, [&](const RawKey& k, json::Value& v, Where& w) -> Status {
      if (Is(k, "token", w)) return StrView(v, w, &d.token);
      if (Is(k, "is_key_frame", w)) {
        seen_key = true;
        return json::GetBool(v, w, &d.is_key_frame);
      }
      if (keyframes_only && seen_key && !d.is_key_frame) return Status::Ok();
      if (Is(k, "sample_token", w)) return StrView(v, w, &d.sample_token);
      if (Is(k, "ego_pose_token", w)) return StrView(v, w, &d.ego_pose_token);
      if (Is(k, "calibrated_sensor_token", w)) return StrView(v, w, &d.calibrated_sensor_token);
      if (Is(k, "filename", w)) return StrView(v, w, &d.filename);
      if (Is(k, "timestamp", w)) return json::GetInt64(v, w, &d.timestamp);
      return Status::Ok();
    }));
    if (d.token.empty()) return Missing(path, row, "", "token");
    if (keyframes_only && !d.is_key_frame) return Status::Ok();
    d.token = strings.Add(d.token);
    d.sample_token = strings.Add(d.sample_token);
    d.ego_pose_token = strings.Add(d.ego_pose_token);
    d.calibrated_sensor_token = strings.Add(d.calibrated_sensor_token);
    d.filename = strings.Add(d.filename);
    out->push_back(d);
    return Status::Ok();
  });
}

// The poses the kept sample_data rows use. A false positive only keeps an extra pose (Resolve
// matches tokens exactly).
Status ReadEgoPoses(TableReader& reader, StringArena& strings, const std::vector<SampleData>& sample_data,
                    std::vector<EgoPose>* out) {
  HashFilter needed_poses(sample_data.size());
  for (const SampleData& d : sample_data) needed_poses.Insert(d.ego_pose_token);
  out->reserve(sample_data.size());
  return reader.Read("ego_pose", true, nullptr, [&](int64_t row, json::Object& o, const std::string& path) {
    EgoPose p;
    bool checked = false, unneeded = false;  // the token came first; no kept sample_data row uses it
    Where where{&path, row, {}, {}};
    NAVI_RETURN_IF_ERROR(ForEachField(o, where, [&](const RawKey& k, json::Value& v, Where& w) -> Status {
      if (Is(k, "token", w)) {
        NAVI_RETURN_IF_ERROR(StrView(v, w, &p.token));
        checked = true;
        unneeded = !needed_poses.MayContain(p.token);
        return Status::Ok();
      }
      if (unneeded) return Status::Ok();
      bool handled;
      NAVI_RETURN_IF_ERROR(ReadPose(k, v, w, &p.pose, &handled));
      if (handled) return Status::Ok();
      if (Is(k, "timestamp", w)) return json::GetInt64(v, w, &p.timestamp);
      return Status::Ok();
    }));
    if (p.token.empty()) return Missing(path, row, "", "token");
    if (checked ? unneeded : !needed_poses.MayContain(p.token)) return Status::Ok();
    NAVI_RETURN_IF_ERROR(CheckRowPose(path, row, p.token, p.pose));
    p.token = strings.Add(p.token);
    out->push_back(p);
    return Status::Ok();
  });
}

Status ReadLogs(TableReader& reader, std::vector<Log>* out) {
  return reader.Read("log", false, nullptr, [&](int64_t row, json::Object& o, const std::string& path) {
    Log l;
    Where where{&path, row, {}, {}};
    NAVI_RETURN_IF_ERROR(ForEachField(o, where, [&](const RawKey& k, json::Value& v, Where& w) -> Status {
      if (Is(k, "token", w)) return Str(v, w, &l.token);
      if (Is(k, "logfile", w)) return Str(v, w, &l.logfile);
      if (Is(k, "location", w)) return Str(v, w, &l.location);
      return Status::Ok();
    }));
    out->push_back(std::move(l));
    return Status::Ok();
  });
}

}  // namespace

Status Database::LoadAnnotationTables(internal::TableReader& reader) {
  NAVI_RETURN_IF_ERROR(ReadSampleAnnotations(reader, annotation_strings_, &annotations, &has_annotations_));
  NAVI_RETURN_IF_ERROR(ReadInstances(reader, annotation_strings_, &instances));
  return ReadCategories(reader, &categories);
}

Status Database::LoadTables(internal::TableReader& reader) {
  NAVI_RETURN_IF_ERROR(ReadScenes(reader, &scenes));
  NAVI_RETURN_IF_ERROR(ReadSamples(reader, strings_, &samples));
  NAVI_RETURN_IF_ERROR(ReadSensors(reader, &sensors));
  NAVI_RETURN_IF_ERROR(ReadCalibratedSensors(reader, &calibrated_sensors));
  NAVI_RETURN_IF_ERROR(ReadSampleData(reader, strings_, options_.keyframes_only, &sample_data));
  NAVI_RETURN_IF_ERROR(ReadEgoPoses(reader, strings_, sample_data, &ego_poses));
  return ReadLogs(reader, &logs);
}

Result<std::unique_ptr<Database>> Database::Load(const std::string& dataroot, const std::string& version,
                                                 const LoadOptions& options) {
  auto db = std::unique_ptr<Database>(new Database());
  db->dataroot_ = dataroot;
  db->version_ = version;
  db->options_ = options;
  const std::string dir = dataroot + "/" + version;
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) {
    return Status::NotFound("{}: no such directory (is --dataroot / --version right?)", dir);
  }
  log::Debug("simdjson kernel: {} ({})", simdjson::get_active_implementation()->name(),
             simdjson::get_active_implementation()->description());
  TableReader reader(dir);
  // The annotation tables do not depend on the others: a second thread reads them meanwhile
  // (joined before Resolve, and on every early return by the jthread's destructor).
  TableReader areader(dir);
  Status annotations_status;
  std::jthread annotations_thread;
  if (options.annotations) {
    annotations_thread = std::jthread([&] { annotations_status = db->LoadAnnotationTables(areader); });
  }
  NAVI_RETURN_IF_ERROR(db->LoadTables(reader));
  if (annotations_thread.joinable()) annotations_thread.join();
  NAVI_RETURN_IF_ERROR(annotations_status);
  db->table_hashes_ = reader.TakeHashes();
  db->table_hashes_.merge(areader.TakeHashes());
  NAVI_RETURN_IF_ERROR(db->Resolve());
  return db;
}

}  // namespace navidrive::nusc
