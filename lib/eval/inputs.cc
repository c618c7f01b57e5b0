#include "eval/inputs.h"

#include <cmath>
#include <limits>

#include <fmt/core.h>

#include "shard/declared.h"
#include "shard/reader.h"
#include "util/logging.h"

namespace navidrive::eval {

using shard::ArrayData;
using shard::TypeId;

int64_t BadInputCounts::total_excluded() const {
  int64_t n = 0;
  for (const auto& [k, v] : excluded) n += v;
  return n;
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

int ChildIndex(const ArrayData& struct_array, std::string_view name) {
  const auto& fields = struct_array.type().children;
  for (size_t i = 0; i < fields.size(); ++i) {
    if (fields[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

// A float32 / float64 value of a numeric array as double.
struct FloatColumn {
  const ArrayData* array = nullptr;
  const float* f32 = nullptr;
  const double* f64 = nullptr;
  double operator[](int64_t i) const {
    if (!array->IsValid(i)) return kNaN;
    return f64 ? f64[i] : static_cast<double>(f32[i]);
  }
};

Result<FloatColumn> AsFloat(const ArrayData& a, const std::string& what) {
  FloatColumn c;
  c.array = &a;
  if (a.type().id == TypeId::kFloat64) {
    c.f64 = reinterpret_cast<const double*>(a.values.data);
  } else if (a.type().id == TypeId::kFloat32) {
    c.f32 = reinterpret_cast<const float*>(a.values.data);
  } else {
    return Status::InvalidData("{}: values are {}, expected float32 or float64", what, a.type().ToString());
  }
  return c;
}

bool AllFinite(const double* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

}  // namespace

Result<ClipTable> LoadClips(const std::string& path) {
  ASSIGN_OR_RETURN(auto reader, shard::ShardReader::Open(path));
  RETURN_IF_ERROR(shard::CheckDeclared(reader->schema(), path, "clips"));
  const shard::Schema& schema = reader->schema();
  ASSIGN_OR_RETURN(const int c_token, reader->ColumnIndex("token"));
  ASSIGN_OR_RETURN(const int c_scene, reader->ColumnIndex("scene_name"));
  ASSIGN_OR_RETURN(const int c_future, reader->ColumnIndex("wp_future"));
  ASSIGN_OR_RETURN(const int c_speed, reader->ColumnIndex("speed_mps"));
  ASSIGN_OR_RETURN(const int c_accel, reader->ColumnIndex("accel_mps2"));
  ASSIGN_OR_RETURN(const int c_yaw_rate, reader->ColumnIndex("yaw_rate_rps"));
  const int c_agents = schema.FieldIndex("agents");
  const int c_images = schema.FieldIndex("image_paths");
  const int c_intr = schema.FieldIndex("cam_intrinsic");
  const int c_extr = schema.FieldIndex("cam_extrinsic");
  const int c_times = schema.FieldIndex("keyframe_time_s");
  constexpr int kPast = 4;  // keyframe_time_s: the 4 past keyframes, then the 12 future ones
  constexpr int kTimes = kPast + kNumFuture;

  ClipTable t;
  t.path = path;
  t.has_agents = c_agents >= 0;
  t.has_cameras = c_images >= 0 && c_intr >= 0 && c_extr >= 0;
  t.has_keyframe_times = c_times >= 0;
  const int64_t n = reader->num_rows();
  t.num_rows = n;
  t.tokens.reserve(n);
  t.scene_names.reserve(n);
  t.gt_xy.resize(n * kValuesPerCandidate);
  t.gt_ok.resize(n);
  t.speed_mps.resize(n);
  t.accel_x_mps2.resize(n);
  t.yaw_rate_rps.resize(n);
  t.ego_ok.resize(n);
  if (t.has_agents) t.agent_offsets.push_back(0);
  if (t.has_keyframe_times) {
    t.future_time_s.resize(n * kNumFuture);
    t.nominal_gt_xy.resize(n * kValuesPerCandidate);
    t.nominal_ok.resize(n);
  }
  if (t.has_cameras) {
    t.cam_front_path.resize(n);
    t.cam_front_intrinsic.resize(n * 9);
    t.cam_front_extrinsic.resize(n * 7);
  }

  int64_t row = 0;
  for (int b = 0; b < reader->num_batches(); ++b) {
    ASSIGN_OR_RETURN(shard::RecordBatch batch, reader->ReadBatch(b));
    ASSIGN_OR_RETURN(auto tokens, shard::AsString(batch.column(c_token)));
    ASSIGN_OR_RETURN(auto scenes, shard::AsString(batch.column(c_scene)));
    ASSIGN_OR_RETURN(auto future, shard::AsFlatFixedSizeList<double>(batch.column(c_future), 36));
    ASSIGN_OR_RETURN(auto speed, shard::AsNumeric<double>(batch.column(c_speed)));
    ASSIGN_OR_RETURN(auto accel, shard::AsFlatFixedSizeList<double>(batch.column(c_accel), 2));
    ASSIGN_OR_RETURN(auto yaw_rate, shard::AsNumeric<double>(batch.column(c_yaw_rate)));

    shard::ListView agents_list;
    const ArrayData* agent_struct = nullptr;
    int ai[6] = {-1, -1, -1, -1, -1, -1};  // frame, x, y, width, length, yaw
    if (t.has_agents) {
      ASSIGN_OR_RETURN(agents_list, shard::AsList(batch.column(c_agents)));
      agent_struct = agents_list.child;
      if (agent_struct->type().id != TypeId::kStruct) {
        return Status::InvalidData("{}: column 'agents' items are {}, expected a struct", path,
                                   agent_struct->type().ToString());
      }
      const char* names[6] = {"frame", "x", "y", "width", "length", "yaw"};
      for (int k = 0; k < 6; ++k) {
        ai[k] = ChildIndex(*agent_struct, names[k]);
        if (ai[k] < 0) return Status::InvalidData("{}: column 'agents' has no field '{}'", path, names[k]);
      }
    }
    shard::NumericView<int8_t> a_frame;
    FloatColumn a_val[5];
    FloatColumn z_col, h_col;
    if (t.has_agents) {
      ASSIGN_OR_RETURN(a_frame, shard::AsNumeric<int8_t>(agent_struct->children[ai[0]]));
      for (int k = 0; k < 5; ++k) {
        ASSIGN_OR_RETURN(a_val[k], AsFloat(agent_struct->children[ai[k + 1]], path + ": agents"));
      }
      if (const int zi = ChildIndex(*agent_struct, "z"); zi >= 0) {
        ASSIGN_OR_RETURN(z_col, AsFloat(agent_struct->children[zi], path + ": agents"));
      }
      if (const int hi = ChildIndex(*agent_struct, "height"); hi >= 0) {
        ASSIGN_OR_RETURN(h_col, AsFloat(agent_struct->children[hi], path + ": agents"));
      }
    }
    shard::StringView images;
    shard::FixedSizeListView images_list;
    shard::NumericView<double> intr, extr;
    if (t.has_cameras) {
      ASSIGN_OR_RETURN(images_list, shard::AsFixedSizeList(batch.column(c_images)));
      if (images_list.list_size != kNumCameras) {
        return Status::InvalidData("{}: image_paths has {} items per row, expected {}", path, images_list.list_size,
                                   kNumCameras);
      }
      ASSIGN_OR_RETURN(images, shard::AsString(*images_list.child));
      ASSIGN_OR_RETURN(intr, shard::AsFlatFixedSizeList<double>(batch.column(c_intr), 9 * kNumCameras));
      ASSIGN_OR_RETURN(extr, shard::AsFlatFixedSizeList<double>(batch.column(c_extr), 7 * kNumCameras));
    }
    shard::NumericView<double> times;
    if (t.has_keyframe_times) {
      auto view = shard::AsFlatFixedSizeList<double>(batch.column(c_times), kTimes);
      if (!view.ok()) {
        return Status::InvalidData("{}: column 'keyframe_time_s' is {}, expected fixed_size_list<float64, {}>: {}",
                                   path, schema.fields[c_times].type.ToString(), kTimes, view.status().message());
      }
      times = *view;
    }

    for (int64_t i = 0; i < batch.num_rows; ++i, ++row) {
      std::string token(tokens[i]);
      if (!t.row_of_token.emplace(token, row).second) {
        return Status::InvalidData("{}: duplicate clip token {} (rows {} and {})", path, token,
                                   t.row_of_token[token], row);
      }
      t.tokens.push_back(std::move(token));
      t.scene_names.emplace_back(scenes[i]);
      double* gt = t.gt_xy.data() + row * kValuesPerCandidate;
      for (int w = 0; w < kNumFuture; ++w) {
        gt[2 * w] = future[i * 36 + 3 * w];
        gt[2 * w + 1] = future[i * 36 + 3 * w + 1];
      }
      t.gt_ok[row] = AllFinite(gt, kValuesPerCandidate);
      t.speed_mps[row] = speed[i];
      t.accel_x_mps2[row] = accel[i * 2];
      t.yaw_rate_rps[row] = yaw_rate[i];
      t.ego_ok[row] = std::isfinite(speed[i]) && std::isfinite(accel[i * 2]) && std::isfinite(yaw_rate[i]);
      if (t.has_keyframe_times) {
        double* ft = t.future_time_s.data() + row * kNumFuture;
        for (int w = 0; w < kNumFuture; ++w) ft[w] = times[i * kTimes + kPast + w];
        t.nominal_ok[row] = t.gt_ok[row] && TruthAtNominalTimes(gt, ft, t.nominal_gt_xy.data() + row * kValuesPerCandidate);
      }
      if (t.has_agents) {
        if (agents_list.IsValid(i)) {
          for (int64_t j = agents_list.begin(i); j < agents_list.end(i); ++j) {
            AgentBox a;
            a.frame = a_frame[j];
            a.box = {a_val[0][j], a_val[1][j], a_val[3][j], a_val[2][j], a_val[4][j]};
            if (!std::isfinite(a.box.cx) || !std::isfinite(a.box.cy) || !std::isfinite(a.box.yaw)) continue;
            if (z_col.array) a.z = z_col[j];
            if (h_col.array) a.height = h_col[j];
            t.agents.push_back(a);
          }
        }
        t.agent_offsets.push_back(static_cast<int64_t>(t.agents.size()));
      }
      if (t.has_cameras) {
        const int64_t item = i * kNumCameras + kCamFront;
        if (images_list.IsValid(i) && images.IsValid(item)) t.cam_front_path[row] = std::string(images[item]);
        for (int k = 0; k < 9; ++k) t.cam_front_intrinsic[row * 9 + k] = intr[i * 54 + kCamFront * 9 + k];
        for (int k = 0; k < 7; ++k) t.cam_front_extrinsic[row * 7 + k] = extr[i * 42 + kCamFront * 7 + k];
      }
    }
  }
  return t;
}

Result<PredictionSet> LoadPredictions(const std::string& path, const std::string& name, const ClipTable& clips,
                                      const LoadPredictionOptions& o) {
  ASSIGN_OR_RETURN(auto reader, shard::ShardReader::Open(path));
  ASSIGN_OR_RETURN(const int c_token, reader->ColumnIndex("token"));
  ASSIGN_OR_RETURN(const int c_wp, reader->ColumnIndex("waypoints"));
  const shard::Schema& schema = reader->schema();
  if (auto kind = schema.GetMetadata("navidrive.schema"); kind && *kind != "predictions") {
    log::Warn("{}: schema metadata says '{}', reading it as predictions", path, *kind);
  }
  if (!schema.fields[c_token].type.is_binary_like()) {
    return Status::InvalidData("{}: column 'token' is {}, expected utf8", path, schema.fields[c_token].type.ToString());
  }
  const shard::DataType& wp_type = schema.fields[c_wp].type;
  if (wp_type.id != TypeId::kList ||
      (wp_type.item().type.id != TypeId::kFixedSizeList && wp_type.item().type.id != TypeId::kList)) {
    return Status::InvalidData("{}: column 'waypoints' is {}, expected list<fixed_size_list<float64, 24>>", path,
                               wp_type.ToString());
  }

  PredictionSet p;
  p.name = name;
  p.path = path;
  p.k = o.k;
  BadInputCounts& bad = p.bad;
  auto exclude = [&](const std::string& reason, std::string_view token, const std::string& detail) {
    ++bad.excluded[reason];
    if (bad.examples.size() < 20) {
      bad.examples.push_back(fmt::format("{}: {}{}", token, reason, detail.empty() ? "" : " (" + detail + ")"));
    }
  };

  // First pass: tokens, to find duplicates (every row of a duplicated token is excluded: which
  // one is right cannot be told).
  std::unordered_map<std::string, int> token_count;
  ASSIGN_OR_RETURN(const auto all_tokens, shard::ReadStringColumn(*reader, "token"));
  for (const auto& t : all_tokens) {
    if (t) ++token_count[*t];
  }

  std::vector<double> cand(kValuesPerCandidate);
  for (int b = 0; b < reader->num_batches(); ++b) {
    ASSIGN_OR_RETURN(shard::RecordBatch batch, reader->ReadBatch(b));
    ASSIGN_OR_RETURN(auto tokens, shard::AsString(batch.column(c_token)));
    ASSIGN_OR_RETURN(auto outer, shard::AsList(batch.column(c_wp)));
    const ArrayData& cand_array = *outer.child;
    const bool fixed = cand_array.type().id == TypeId::kFixedSizeList;
    int32_t fixed_size = 0;
    const int32_t* inner_offsets = nullptr;
    const ArrayData* values_array = nullptr;
    if (fixed) {
      ASSIGN_OR_RETURN(auto v, shard::AsFixedSizeList(cand_array));
      fixed_size = v.list_size;
      values_array = v.child;
    } else {
      ASSIGN_OR_RETURN(auto v, shard::AsList(cand_array));
      inner_offsets = v.offsets;
      values_array = v.child;
    }
    ASSIGN_OR_RETURN(FloatColumn values, AsFloat(*values_array, path + ": waypoints"));

    for (int64_t i = 0; i < batch.num_rows; ++i) {
      ++bad.rows_total;
      const std::string_view token = tokens.IsValid(i) ? tokens[i] : std::string_view("<null>");
      if (!tokens.IsValid(i)) {
        exclude("null_row", token, "null token");
        continue;
      }
      const std::string token_s(token);
      if (token_count[token_s] > 1) {
        exclude("duplicate_token", token, fmt::format("{} rows", token_count[token_s]));
        continue;
      }
      auto it = clips.row_of_token.find(token_s);
      if (it == clips.row_of_token.end()) {
        exclude("token_not_in_clips", token, "");
        continue;
      }
      if (!outer.IsValid(i)) {
        exclude("null_row", token, "null waypoints");
        continue;
      }
      const int64_t count = outer.size(i);
      if (count == 0) {
        exclude("no_candidates", token, "");
        continue;
      }
      if (p.k == 0) p.k = static_cast<int>(count);  // the first usable row sets K
      if (count < p.k) {
        exclude(o.k > 0 ? "fewer_than_k" : "candidate_count_mismatch", token,
                fmt::format("{} candidates, K = {}", count, p.k));
        continue;
      }
      if (o.k == 0 && count != p.k) {
        exclude("candidate_count_mismatch", token, fmt::format("{} candidates, K = {}", count, p.k));
        continue;
      }
      const int64_t row_offset = static_cast<int64_t>(p.xy.size()) / kValuesPerCandidate;
      int32_t kept = 0;
      std::string first_bad, first_detail;
      for (int c = 0; c < p.k; ++c) {
        const int64_t ci = outer.begin(i) + c;
        std::string why, detail;
        int64_t begin = 0, size = 0;
        if (fixed) {
          begin = ci * fixed_size;
          size = fixed_size;
        } else {
          begin = inner_offsets[ci];
          size = inner_offsets[ci + 1] - inner_offsets[ci];
        }
        if (!cand_array.IsValid(ci)) {
          why = "null_candidate";
        } else if (size != kValuesPerCandidate) {
          why = "wrong_waypoint_count";
          detail = fmt::format("candidate {}: {} values = {} points, expected {} (12 x 2)", c, size, size / 2.0,
                               kValuesPerCandidate);
        } else {
          for (int v = 0; v < kValuesPerCandidate; ++v) cand[v] = values[begin + v];
          if (!AllFinite(cand.data(), kValuesPerCandidate)) {
            why = "non_finite";
            detail = fmt::format("candidate {}", c);
          }
        }
        if (!why.empty()) {
          if (first_bad.empty()) {
            first_bad = why;
            first_detail = detail;
          }
          if (!o.drop_invalid_candidates) break;
          ++bad.candidates_dropped;
          continue;
        }
        p.xy.insert(p.xy.end(), cand.begin(), cand.end());
        ++kept;
      }
      const bool row_ok = o.drop_invalid_candidates ? kept > 0 : first_bad.empty();
      if (!row_ok) {
        p.xy.resize(row_offset * kValuesPerCandidate);
        exclude(first_bad, token, first_detail);
        continue;
      }
      if (!clips.gt_ok[it->second]) {
        p.xy.resize(row_offset * kValuesPerCandidate);
        exclude("gt_non_finite", token, "the clip's ground truth has NaN / inf");
        continue;
      }
      if (kept != p.k) ++bad.rows_partial_k;
      p.clip_row.push_back(it->second);
      p.num_candidates.push_back(kept);
      p.offsets.push_back(row_offset);
      ++bad.rows_scored;
    }
  }
  if (p.k == 0) p.k = o.k;
  return p;
}

Result<std::unordered_map<std::string, std::string>> LoadTokenStrings(const std::string& path,
                                                                      const std::string& kind,
                                                                      const std::string& column) {
  ASSIGN_OR_RETURN(auto reader, shard::ShardReader::Open(path));
  if (auto declared = reader->schema().GetMetadata("navidrive.schema"); declared && *declared != kind) {
    log::Warn("{}: schema metadata says '{}', reading it as {}", path, *declared, kind);
  }
  ASSIGN_OR_RETURN(auto tokens, shard::ReadStringColumn(*reader, "token"));
  ASSIGN_OR_RETURN(auto values, shard::ReadStringColumn(*reader, column));
  std::unordered_map<std::string, std::string> out;
  for (size_t i = 0; i < tokens.size(); ++i) {
    if (tokens[i] && values[i]) out.emplace(std::move(*tokens[i]), std::move(*values[i]));
  }
  return out;
}

}  // namespace navidrive::eval
