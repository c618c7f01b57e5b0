#include "eval/paper_import.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <unordered_set>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval/internal/params_json.h"
#include "eval/metrics.h"
#include "shard/declared.h"
#include "shard/writer.h"
#include "util/file.h"
#include "util/hash.h"
#include "util/logging.h"

namespace navidrive::eval {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
using nlohmann::json;

// 12 (x, y) pairs of numbers, or false.
bool ParseTrajectory(const json& j, double* out) {
  if (!j.is_array() || j.size() != kNumFuture) return false;
  for (int i = 0; i < kNumFuture; ++i) {
    const json& p = j[i];
    if (!p.is_array() || p.size() < 2 || !p[0].is_number() || !p[1].is_number()) return false;
    out[2 * i] = p[0].get<double>();
    out[2 * i + 1] = p[1].get<double>();
    if (!std::isfinite(out[2 * i]) || !std::isfinite(out[2 * i + 1])) return false;
  }
  return true;
}

struct Row {
  std::string token;
  std::vector<double> candidates;  // K x 24
  bool has_gt = false;
  double gt[kValuesPerCandidate];
};

// The token of a line: a string, or a one-element list of one; nullptr when neither.
const json* TokenOf(const json& j) {
  const json* tok = j.contains("token") ? &j["token"] : nullptr;
  if (tok && tok->is_array() && tok->size() == 1) tok = &(*tok)[0];
  if (!tok || !tok->is_string() || tok->get<std::string>().empty()) return nullptr;
  return tok;
}

// The candidates of a line: pred_waypoints [K][N][2] (or a lone [N][2]), else predicted_output
// [N][2]; nullopt when the line has neither as a list.
std::optional<std::vector<const json*>> CandidatesOf(const json& j) {
  const json* preds = nullptr;
  bool multi = true;
  if (j.contains("pred_waypoints")) {
    preds = &j["pred_waypoints"];
  } else if (j.contains("predicted_output")) {
    preds = &j["predicted_output"];
    multi = false;
  }
  if (!preds || !preds->is_array()) return std::nullopt;
  // A list whose first element's first element is a number is one trajectory, not K.
  if (multi && !preds->empty() && (*preds)[0].is_array() && !(*preds)[0].empty() && (*preds)[0][0].is_number()) {
    multi = false;
  }
  if (!multi) return std::vector<const json*>{preds};
  std::vector<const json*> cands;
  for (const json& c : *preds) cands.push_back(&c);
  return cands;
}

// One JSONL line into `r`; returns why the line is skipped, or nullptr when it is kept.
const char* ParseLine(const std::string& line, Row* r, PaperImportStats* st) {
  if (line.find_first_not_of(" \t\r") == std::string::npos) return "blank";
  const json j = json::parse(line, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return "malformed JSON";
  const json* tok = TokenOf(j);
  if (!tok) return "no token";
  r->token = tok->get<std::string>();
  const std::optional<std::vector<const json*>> cands = CandidatesOf(j);
  if (!cands) return "no pred_waypoints / predicted_output";
  double buf[kValuesPerCandidate];
  for (const json* c : *cands) {
    ++st->candidates;
    if (ParseTrajectory(*c, buf)) {
      r->candidates.insert(r->candidates.end(), buf, buf + kValuesPerCandidate);
    } else {
      ++st->candidates_unusable;
      r->candidates.insert(r->candidates.end(), kValuesPerCandidate, kNaN);
    }
  }
  if (!j.contains("gt_waypoints")) return nullptr;
  if (!ParseTrajectory(j["gt_waypoints"], r->gt)) return "gt_waypoints not 12 (x, y) numbers";
  r->has_gt = true;
  ++st->rows_with_gt;
  return nullptr;
}

Result<std::vector<Row>> ReadLines(const std::string& path, PaperImportStats* st) {
  std::ifstream in(path);
  if (!in) return Status::IOError("cannot open {}", path);
  std::vector<Row> rows;
  std::unordered_set<std::string> seen;
  std::string line;
  while (std::getline(in, line)) {
    ++st->lines;
    Row r;
    if (const char* skip = ParseLine(line, &r, st)) {
      ++st->lines_skipped[skip];
      continue;
    }
    // Duplicates are kept: eval-l2 reports and excludes them (the import does not pick one).
    if (!seen.insert(r.token).second) log::Warn("{}:{}: duplicate token {}", path, st->lines, r.token);
    rows.push_back(std::move(r));
  }
  st->rows = static_cast<int64_t>(rows.size());
  if (rows.empty()) return Status::InvalidData("{}: no usable line ({} lines)", path, st->lines);
  return rows;
}

struct Provenance {
  std::string params_json;
  std::string input_hash;
};

Result<std::unique_ptr<shard::ShardWriter>> OpenShard(const std::string& kind, const std::string& path,
                                                      const Provenance& from) {
  NAVI_ASSIGN_OR_RETURN(const shard::DeclaredSchema* declared, shard::FindDeclaredSchema(kind));
  shard::Schema schema = declared->ToSchema();
  shard::ShardMetadata meta = declared->BaseMetadata("eval-l2 import-paper");
  meta.params_json = from.params_json;
  meta.input_hashes = {{"paper_jsonl", from.input_hash}};
  meta.StampOnto(&schema);
  return shard::ShardWriter::Open(path, schema);
}

Status WritePredictions(const std::vector<Row>& rows, const std::string& path, const Provenance& from) {
  NAVI_ASSIGN_OR_RETURN(auto writer, OpenShard("predictions", path, from));
  auto& token = writer->column<shard::StringBuilder>("token");
  auto& wp = writer->column<shard::ListBuilder>("waypoints");
  auto& cand = wp.child_as<shard::FixedSizeListBuilder>();
  for (const Row& r : rows) {
    NAVI_RETURN_IF_ERROR(token.Append(r.token));
    wp.Append();
    for (size_t c = 0; c < r.candidates.size() / kValuesPerCandidate; ++c) {
      cand.AppendValues(r.candidates.data() + c * kValuesPerCandidate);
    }
    NAVI_RETURN_IF_ERROR(writer->EndRows(1));
  }
  return writer->Finish();
}

// wp_future (x, y, yaw) from the layout's (x, y): the yaw is each segment's heading, kept over
// segments under 5 cm.
void FutureFromGt(const double* gt, double* future) {
  double px = 0, py = 0, yaw = 0;
  for (int i = 0; i < kNumFuture; ++i) {
    const double x = gt[2 * i], y = gt[2 * i + 1];
    if (std::hypot(x - px, y - py) > 0.05) yaw = std::atan2(y - py, x - px);
    future[3 * i] = x;
    future[3 * i + 1] = y;
    future[3 * i + 2] = yaw;
    px = x;
    py = y;
  }
}

Status AppendClip(shard::ShardWriter& w, const Row& r, const std::string& scene_name) {
  NAVI_RETURN_IF_ERROR(w.column<shard::StringBuilder>("token").Append(r.token));
  NAVI_RETURN_IF_ERROR(w.column<shard::StringBuilder>("scene_name").Append(scene_name));
  w.column<shard::NumericBuilder<int64_t>>("timestamp_us").Append(0);
  double past[clip::kPastWidth];
  std::fill(past, past + clip::kPastWidth, kNaN);
  w.column<shard::FixedSizeListBuilder>("wp_past").AppendValues(past);
  double future[clip::kFutureWidth];
  FutureFromGt(r.gt, future);
  w.column<shard::FixedSizeListBuilder>("wp_future").AppendValues(future);
  w.column<shard::NumericBuilder<double>>("speed_mps").Append(kNaN);
  const double accel[2] = {kNaN, kNaN};
  w.column<shard::FixedSizeListBuilder>("accel_mps2").AppendValues(accel);
  w.column<shard::NumericBuilder<double>>("yaw_rate_rps").Append(kNaN);
  NAVI_RETURN_IF_ERROR(w.column<shard::StringBuilder>("ego_state_source").Append("paper_layout_unknown"));
  return w.EndRows(1);
}

Status WriteClips(const std::vector<Row>& rows, const PaperImportOptions& o, const Provenance& from) {
  NAVI_ASSIGN_OR_RETURN(auto writer, OpenShard("clips", o.clips_out_path, from));
  std::unordered_set<std::string> written;
  for (const Row& r : rows) {
    if (!written.insert(r.token).second) continue;  // a clips shard is keyed by token
    NAVI_RETURN_IF_ERROR(AppendClip(*writer, r, o.scene_name));
  }
  return writer->Finish();
}

}  // namespace

Status PaperImportOptions::Check() const {
  if (input_path.empty()) return Status::InvalidArgument("import-paper: give the inference JSONL file");
  if (out_path.empty()) return Status::InvalidArgument("import-paper: --out is required");
  if (!clips_out_path.empty() && clips_out_path == out_path) {
    return Status::InvalidArgument("import-paper: --clips-out and --out are the same file");
  }
  return Status::Ok();
}

Status ImportPaperLayout(const PaperImportOptions& o, PaperImportStats* stats_out) {
  NAVI_RETURN_IF_ERROR(o.Check());
  PaperImportStats st;
  NAVI_ASSIGN_OR_RETURN(const std::vector<Row> rows, ReadLines(o.input_path, &st));
  nlohmann::ordered_json params;
  params["source"] = "paper inference layout";
  params["unusable_candidates"] = st.candidates_unusable;
  Provenance from{ParamsJsonText(params), ""};
  NAVI_ASSIGN_OR_RETURN(from.input_hash, HashFile(o.input_path));
  // Refused before either output is written: a failed run leaves neither.
  if (!o.clips_out_path.empty() && st.rows_with_gt != st.rows) {
    return Status::InvalidData("{}: --clips-out needs gt_waypoints on every line ({} of {} have it)", o.input_path,
                               st.rows_with_gt, st.rows);
  }
  NAVI_RETURN_IF_ERROR(WritePredictions(rows, o.out_path, from));
  if (!o.clips_out_path.empty()) {
    const Status clips = WriteClips(rows, o, from);
    if (!clips.ok()) RemoveWrittenOutput(o.out_path);
    NAVI_RETURN_IF_ERROR(clips);
  }
  log::Info("import-paper: {} lines -> {} rows ({} with ground truth), {} candidates of which {} unusable (NaN)",
            st.lines, st.rows, st.rows_with_gt, st.candidates, st.candidates_unusable);
  for (const auto& [reason, n] : st.lines_skipped) log::Warn("import-paper: skipped {} lines: {}", n, reason);
  if (stats_out) *stats_out = st;
  return Status::Ok();
}

}  // namespace navidrive::eval
