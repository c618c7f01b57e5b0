#include "eval/inputs.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/core.h>

#include "clip/clips_shard.h"
#include "clip/predictions_shard.h"
#include "clip/row_shards.h"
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

bool AllFinite(const double* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

// The first of n values beyond kMaxAbsCoordinateM, or -1.
int FirstImplausible(const double* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (std::abs(v[i]) > kMaxAbsCoordinateM) return i;
  }
  return -1;
}

double ValueOrNaN(const shard::NumericView<double>& v, int64_t i) { return v.IsValid(i) ? v[i] : kNaN; }

ClipTable EmptyClipTable(const clip::ClipsReader& reader) {
  using clip::ClipsColumn;
  ClipTable t;
  t.path = reader.path();
  t.has_agents = reader.has(ClipsColumn::kAgents);
  t.has_cameras = reader.has(ClipsColumn::kImagePaths) && reader.has(ClipsColumn::kCamIntrinsic) &&
                  reader.has(ClipsColumn::kCamExtrinsic);
  // The nominal-time diagnostic re-times all 12 future keyframes; keyframe-protocol clips hold 6.
  t.has_keyframe_times = reader.has(ClipsColumn::kKeyframeTimeS) && !reader.has(ClipsColumn::kKeyframeValid);
  const int64_t n = reader.num_rows();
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
  t.keyframe_protocol = reader.has(ClipsColumn::kKeyframeValid);
  t.future_held.assign(n, kNumFuture);
  if (t.has_keyframe_times) {
    t.future_time_s.resize(n * kNumFuture);
    t.nominal_gt_xy.resize(n * kValuesPerCandidate);
    t.nominal_ok.resize(n);
  }
  if (t.has_cameras) {
    t.cam_front_path.resize(n);
    t.cam_front_intrinsic.resize(n * clip::kIntrinsicValues);
    t.cam_front_extrinsic.resize(n * clip::kExtrinsicValues);
  }
  return t;
}

// Token, ground truth (x, y of each future waypoint) and ego state of clip `row`.
Status AddTruthAndEgo(const clip::ClipsBatch& b, int64_t i, int64_t row, const clip::PlausibilityBounds& plausible,
                      ClipTable* t) {
  std::string token(b.token[i]);
  if (!t->row_of_token.emplace(token, row).second) {
    return Status::InvalidData("{}: duplicate clip token {} (rows {} and {})", t->path, token, t->row_of_token[token],
                               row);
  }
  t->tokens.push_back(std::move(token));
  t->scene_names.emplace_back(b.scene_name[i]);
  double* gt = t->gt_xy.data() + row * kValuesPerCandidate;
  const double* future = b.wp_future.row(i);
  for (int w = 0; w < kNumFuture; ++w) {
    gt[2 * w] = future[clip::kValuesPerWaypoint * w];
    gt[2 * w + 1] = future[clip::kValuesPerWaypoint * w + 1];
  }
  t->gt_ok[row] = AllFinite(gt, kValuesPerCandidate) && FirstImplausible(gt, kValuesPerCandidate) < 0;
  const double speed = b.speed_mps[i], accel_x = b.accel_mps2.at(i, 0), yaw_rate = b.yaw_rate_rps[i];
  t->speed_mps[row] = speed;
  t->accel_x_mps2[row] = accel_x;
  t->yaw_rate_rps[row] = yaw_rate;
  t->ego_ok[row] = std::isfinite(speed) && std::isfinite(accel_x) && std::isfinite(yaw_rate) &&
                   clip::ImplausibleEgoState(speed, accel_x, b.accel_mps2.at(i, 1), plausible).empty();
  return Status::Ok();
}

void AddKeyframeTimes(const clip::Float64Rows& times, int64_t i, int64_t row, ClipTable* t) {
  double* ft = t->future_time_s.data() + row * kNumFuture;
  for (int w = 0; w < kNumFuture; ++w) ft[w] = times.at(i, clip::kNumPast + w);
  t->nominal_ok[row] = t->gt_ok[row] && TruthAtNominalTimes(t->gt(row), ft, t->nominal_gt_xy.data() + row * kValuesPerCandidate);
}

// The boxes of clip i with a finite centre and heading.
void AddAgents(const clip::AgentsView& a, int64_t i, ClipTable* t) {
  if (a.list.IsValid(i)) {
    for (int64_t j = a.list.begin(i); j < a.list.end(i); ++j) {
      AgentBox box;
      box.frame = a.frame[j];
      box.box = {ValueOrNaN(a.x, j), ValueOrNaN(a.y, j), ValueOrNaN(a.length, j), ValueOrNaN(a.width, j),
                 ValueOrNaN(a.yaw, j)};
      if (!std::isfinite(box.box.cx) || !std::isfinite(box.box.cy) || !std::isfinite(box.box.yaw)) continue;
      box.z = ValueOrNaN(a.z, j);
      box.height = ValueOrNaN(a.height, j);
      t->agents.push_back(box);
    }
  }
  t->agent_offsets.push_back(static_cast<int64_t>(t->agents.size()));
}

void AddFrontCamera(const clip::ClipsBatch& b, int64_t i, int64_t row, ClipTable* t) {
  using clip::kCamFront, clip::kIntrinsicValues, clip::kExtrinsicValues;
  if (auto path = b.image_paths->camera(i, kCamFront)) t->cam_front_path[row] = std::string(*path);
  for (int k = 0; k < kIntrinsicValues; ++k) {
    t->cam_front_intrinsic[row * kIntrinsicValues + k] = b.cam_intrinsic->at(i, kCamFront * kIntrinsicValues + k);
  }
  for (int k = 0; k < kExtrinsicValues; ++k) {
    t->cam_front_extrinsic[row * kExtrinsicValues + k] = b.cam_extrinsic->at(i, kCamFront * kExtrinsicValues + k);
  }
}

// Keyframe-protocol clips: the horizon is 3 s (6 waypoints) unless a clip holds all 12; a clip
// short of it is not FutureOk.
Status SetHorizon(ClipTable* t) {
  if (!t->keyframe_protocol) return Status::Ok();
  const int most = t->future_held.empty() ? 0 : *std::max_element(t->future_held.begin(), t->future_held.end());
  if (most < kShortHorizonWaypoints) {
    return Status::InvalidData("{}: no clip holds {} s of future keyframes (keyframe_valid): nothing to score",
                               t->path, kShortHorizonWaypoints * kStepS);
  }
  t->horizon_waypoints = most >= kNumFuture ? kNumFuture : kShortHorizonWaypoints;
  for (int64_t r = 0; r < t->num_rows; ++r) t->short_future += !t->FutureOk(r);
  return Status::Ok();
}

}  // namespace

Result<ClipTable> LoadClips(const std::string& path, const clip::PlausibilityBounds& plausible) {
  NAVI_ASSIGN_OR_RETURN(auto reader, clip::ClipsReader::Open(path));
  reader->AcceptPartialClips();
  ClipTable t = EmptyClipTable(*reader);
  for (int b = 0; b < reader->num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(clip::ClipsBatch batch, reader->ReadBatch(b));
    for (int64_t i = 0; i < batch.num_rows; ++i) {
      const int64_t row = batch.first_row + i;
      NAVI_RETURN_IF_ERROR(AddTruthAndEgo(batch, i, row, plausible, &t));
      if (batch.keyframe_valid) t.future_held[row] = static_cast<int8_t>(batch.keyframe_valid->FutureHeld(i));
      if (t.has_keyframe_times) AddKeyframeTimes(*batch.keyframe_time_s, i, row, &t);
      if (t.has_agents) AddAgents(*batch.agents, i, &t);
      if (t.has_cameras) AddFrontCamera(batch, i, row, &t);
    }
  }
  NAVI_RETURN_IF_ERROR(SetHorizon(&t));
  return t;
}

namespace {

// Scores rows into a PredictionSet, excluding each bad one under its first reason.
class PredictionLoader {
 public:
  PredictionLoader(const ClipTable& clips, const LoadPredictionOptions& o, PredictionSet* p)
      : clips_(clips), o_(o), p_(*p), cand_(kValuesPerCandidate) {}

  // Every row of a duplicated token is excluded: which one is right cannot be told.
  void CountTokens(const std::vector<std::optional<std::string>>& tokens) {
    for (const auto& t : tokens) {
      if (t) ++token_count_[*t];
    }
  }
  void AddRow(const shard::StringView& tokens, const clip::CandidateLists& lists, int64_t i);

 private:
  void Exclude(const std::string& reason, std::string_view token, const std::string& detail) {
    ++p_.bad.excluded[reason];
    if (p_.bad.examples.size() < 20) {
      p_.bad.examples.push_back(fmt::format("{}: {}{}", token, reason, detail.empty() ? "" : " (" + detail + ")"));
    }
  }
  // The clips row of row i, or -1 when the row is excluded before its candidates are looked at.
  int64_t ClipRow(const shard::StringView& tokens, const clip::CandidateLists& lists, int64_t i);
  // Why candidate c of row i is unusable ("" when it is usable: then it is in cand_).
  std::string CheckCandidate(const clip::CandidateLists& lists, int64_t i, int c, std::string* detail);

  const ClipTable& clips_;
  const LoadPredictionOptions& o_;
  PredictionSet& p_;
  std::unordered_map<std::string, int> token_count_;
  std::vector<double> cand_;
  bool horizon_known_ = false;  // p_.num_waypoints set by a usable candidate
};

int64_t PredictionLoader::ClipRow(const shard::StringView& tokens, const clip::CandidateLists& lists, int64_t i) {
  const std::string_view token = tokens.IsValid(i) ? tokens[i] : std::string_view("<null>");
  if (!tokens.IsValid(i)) return Exclude("null_row", token, "null token"), -1;
  const std::string token_s(token);
  if (token_count_[token_s] > 1) {
    return Exclude("duplicate_token", token, fmt::format("{} rows", token_count_[token_s])), -1;
  }
  auto it = clips_.row_of_token.find(token_s);
  if (it == clips_.row_of_token.end()) return Exclude("token_not_in_clips", token, ""), -1;
  if (!lists.outer.IsValid(i)) return Exclude("null_row", token, "null waypoints"), -1;
  const int64_t count = lists.outer.size(i);
  if (count == 0) return Exclude("no_candidates", token, ""), -1;
  if (p_.k == 0) p_.k = static_cast<int>(count);  // the first usable row sets K
  if (count < p_.k) {
    Exclude(o_.k > 0 ? "fewer_than_k" : "candidate_count_mismatch", token,
            fmt::format("{} candidates, K = {}", count, p_.k));
    return -1;
  }
  if (o_.k == 0 && count != p_.k) {
    return Exclude("candidate_count_mismatch", token, fmt::format("{} candidates, K = {}", count, p_.k)), -1;
  }
  return it->second;
}

std::string PredictionLoader::CheckCandidate(const clip::CandidateLists& lists, int64_t i, int c, std::string* detail) {
  const int64_t ci = lists.outer.begin(i) + c;
  const int64_t begin = lists.begin(ci), size = lists.size(ci);
  if (!lists.candidates->IsValid(ci)) return "null_candidate";
  constexpr int kShortValues = 2 * kShortHorizonWaypoints;
  if (size != kValuesPerCandidate && size != kShortValues) {
    *detail = fmt::format("candidate {}: {} values = {} points, expected 12 x 2 (6 s) or 6 x 2 (3 s)", c, size,
                          size / 2.0);
    return "wrong_waypoint_count";
  }
  std::fill(cand_.begin(), cand_.end(), NAN);
  for (int v = 0; v < size; ++v) cand_[v] = lists.values[begin + v];
  // 24 values whose last 12 are all NaN: a 3 s candidate padded to the declared width.
  const bool padded = size == kValuesPerCandidate &&
                      std::all_of(cand_.begin() + kShortValues, cand_.end(), [](double v) { return std::isnan(v); });
  const int n = size == kShortValues || padded ? kShortHorizonWaypoints : kNumFuture;
  if (!AllFinite(cand_.data(), 2 * n)) {
    *detail = fmt::format("candidate {}", c);
    return "non_finite";
  }
  if (const int v = FirstImplausible(cand_.data(), 2 * n); v >= 0) {
    *detail = fmt::format("candidate {}, waypoint {}: {} = {:g} m, beyond {:g} m", c, v / 2, v % 2 ? "y" : "x", cand_[v],
                          kMaxAbsCoordinateM);
    return "implausible_value";
  }
  if (!horizon_known_) {
    p_.num_waypoints = n;
    horizon_known_ = true;
  } else if (n != p_.num_waypoints) {
    *detail = fmt::format("candidate {}: {} waypoints, the shard's first scored row has {}", c, n, p_.num_waypoints);
    return "horizon_mismatch";
  }
  return "";
}

void PredictionLoader::AddRow(const shard::StringView& tokens, const clip::CandidateLists& lists, int64_t i) {
  ++p_.bad.rows_total;
  const int64_t clip_row = ClipRow(tokens, lists, i);
  if (clip_row < 0) return;
  const std::string_view token = tokens[i];
  const int64_t row_offset = static_cast<int64_t>(p_.xy.size()) / kValuesPerCandidate;
  int32_t kept = 0;
  std::string first_bad, first_detail;
  for (int c = 0; c < p_.k; ++c) {
    std::string detail;
    const std::string why = CheckCandidate(lists, i, c, &detail);
    if (!why.empty()) {
      if (first_bad.empty()) first_bad = why, first_detail = detail;
      if (!o_.drop_invalid_candidates) break;
      ++p_.bad.candidates_dropped;
      continue;
    }
    p_.xy.insert(p_.xy.end(), cand_.begin(), cand_.end());
    ++kept;
  }
  const bool row_ok = o_.drop_invalid_candidates ? kept > 0 : first_bad.empty();
  if (row_ok && clips_.gt_ok[clip_row] && !clips_.FutureOk(clip_row)) {
    // Not scored, but kept (its candidates stay in xy) for UniAD's masked at-time rule.
    Exclude("short_future", token, "the keyframe-protocol clip holds less than 3 s of future");
    p_.short_clip_row.push_back(clip_row);
    p_.short_offsets.push_back(row_offset);
    p_.short_num_candidates.push_back(kept);
    return;
  }
  if (!row_ok || !clips_.gt_ok[clip_row]) {
    p_.xy.resize(row_offset * kValuesPerCandidate);
    if (!row_ok) {
      Exclude(first_bad, token, first_detail);
    } else {
      Exclude("gt_non_finite", token, "the clip's ground truth has NaN / inf or a coordinate beyond 1e6 m");
    }
    return;
  }
  if (kept != p_.k) ++p_.bad.rows_partial_k;
  p_.clip_row.push_back(clip_row);
  p_.num_candidates.push_back(kept);
  p_.offsets.push_back(row_offset);
  ++p_.bad.rows_scored;
}

}  // namespace

Result<PredictionSet> LoadPredictions(const std::string& path, const std::string& name, const ClipTable& clips,
                                      const LoadPredictionOptions& o) {
  NAVI_ASSIGN_OR_RETURN(auto reader, clip::PredictionsReader::Open(path));
  PredictionSet p;
  p.name = name;
  p.path = path;
  p.k = o.k;
  PredictionLoader loader(clips, o, &p);
  NAVI_ASSIGN_OR_RETURN(const auto all_tokens, reader->ReadTokens());
  loader.CountTokens(all_tokens);
  for (int b = 0; b < reader->num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(clip::PredictionsBatch batch, reader->ReadBatch(b));
    for (int64_t i = 0; i < batch.num_rows; ++i) loader.AddRow(batch.token, batch.waypoints, i);
  }
  if (p.k == 0) p.k = o.k;
  p.num_waypoints = std::min(p.num_waypoints, clips.horizon_waypoints);
  return p;
}

Result<std::unordered_map<std::string, std::string>> LoadTokenStrings(const std::string& path,
                                                                      const std::string& kind,
                                                                      const std::string& column) {
  NAVI_ASSIGN_OR_RETURN(clip::TokenStrings t, clip::ReadTokenStrings(path, kind, column, clip::KindCheck::kWarn));
  std::unordered_map<std::string, std::string> out;
  for (size_t i = 0; i < t.tokens.size(); ++i) {
    if (t.tokens[i] && t.values[i]) out.emplace(std::move(*t.tokens[i]), std::move(*t.values[i]));
  }
  return out;
}

}  // namespace navidrive::eval
