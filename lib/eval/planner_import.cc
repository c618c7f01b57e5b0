#include "eval/planner_import.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <unordered_map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "clip/clips_shard.h"
#include "eval/internal/params_json.h"
#include "eval/internal/planner_rows.h"
#include "eval/metrics.h"
#include "eval/paper_import.h"
#include "nusc/geometry.h"
#include "shard/declared.h"
#include "shard/writer.h"
#include "util/hash.h"
#include "util/logging.h"

namespace navidrive::eval {

namespace {

// What the import needs of a clip: its truth's first waypoint and, for --frame global, its pose.
struct ClipRef {
  double first_x = 0, first_y = 0;
  bool has_pose = false;
  double tx = 0, ty = 0, yaw = 0;
};

Result<std::unordered_map<std::string, ClipRef>> ReadClipRefs(const std::string& path) {
  NAVI_ASSIGN_OR_RETURN(auto reader, clip::ClipsReader::Open(path));
  reader->AcceptPartialClips();  // keyframe-protocol samples: eval-l2 scores them
  std::unordered_map<std::string, ClipRef> refs;
  for (int b = 0; b < reader->num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(clip::ClipsBatch batch, reader->ReadBatch(b));
    for (int64_t i = 0; i < batch.num_rows; ++i) {
      ClipRef r;
      r.first_x = batch.wp_future.at(i, 0), r.first_y = batch.wp_future.at(i, 1);
      if (batch.ego_pose_world && batch.ego_pose_world->IsValid(i)) {
        const double* p = batch.ego_pose_world->row(i);  // tx, ty, tz, qw, qx, qy, qz
        r.has_pose = true;
        r.tx = p[0], r.ty = p[1];
        r.yaw = nusc::YawOf({p[3], p[4], p[5], p[6]});
      }
      refs.emplace(std::string(batch.token[i]), r);
    }
  }
  return refs;
}

// Into the ego frame of the clip's current keyframe (x forward, y left), in place.
Status ToEgoFrame(PlannerFrame frame, const ClipRef& ref, const PlannerRow& r, const std::string& path,
                  std::vector<double>* xy) {
  for (size_t i = 0; i + 1 < xy->size(); i += 2) {
    const double a = (*xy)[i], b = (*xy)[i + 1];
    if (frame == PlannerFrame::kNuScenes) {  // x right, y forward
      (*xy)[i] = b, (*xy)[i + 1] = -a;
    } else if (frame == PlannerFrame::kGlobal) {
      if (!ref.has_pose) {
        return Status::InvalidData("{}:{}: token {}: --frame global needs the clip's ego_pose_world, which the clips "
                                   "shard does not hold for it",
                                   path, r.line, r.token);
      }
      const double dx = a - ref.tx, dy = b - ref.ty, c = std::cos(ref.yaw), s = std::sin(ref.yaw);
      (*xy)[i] = c * dx + s * dy, (*xy)[i + 1] = -s * dx + c * dy;
    }
  }
  return Status::Ok();
}

Status CheckValues(const PlannerRow& r, const std::vector<double>& xy, size_t c, const std::string& path) {
  for (size_t v = 0; v < xy.size(); ++v) {
    if (!std::isfinite(xy[v]) || std::fabs(xy[v]) > kMaxAbsCoordinateM) {
      return Status::InvalidData("{}:{}: token {}: candidate {}, waypoint {}: {} = {} (not a finite coordinate within "
                                 "{:g} m)",
                                 path, r.line, r.token, c, v / 2 + 1, v % 2 ? "y" : "x", xy[v], kMaxAbsCoordinateM);
    }
  }
  return Status::Ok();
}

// The row's candidates in the ego frame, best score first, each padded to 12 waypoints with NaN.
Result<std::vector<double>> Candidates(const PlannerRow& r, const ClipRef& ref, const PlannerImportOptions& o) {
  std::vector<size_t> order(r.candidates.size());
  std::iota(order.begin(), order.end(), size_t{0});
  if (!r.scores.empty()) {
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return r.scores[a] > r.scores[b]; });
  }
  std::vector<double> out;
  for (size_t c : order) {
    std::vector<double> xy = r.candidates[c];
    NAVI_RETURN_IF_ERROR(ToEgoFrame(o.frame, ref, r, o.input_path, &xy));
    NAVI_RETURN_IF_ERROR(CheckValues(r, xy, c, o.input_path));
    xy.resize(kValuesPerCandidate, NAN);
    out.insert(out.end(), xy.begin(), xy.end());
  }
  return out;
}

// The truth moves (first waypoint over 0.5 m away), and the plan's first waypoint points more than
// 60 degrees away from it (a frame mix-up turns forward into sideways or backwards).
void CountDirection(const ClipRef& ref, const std::vector<double>& cand, PlannerImportStats* st) {
  const double truth = std::hypot(ref.first_x, ref.first_y), plan = std::hypot(cand[0], cand[1]);
  if (truth <= 0.5) return;
  ++st->moving;
  if (cand[0] * ref.first_x + cand[1] * ref.first_y < 0.5 * truth * plan) ++st->moving_backwards;
}

Status Write(const std::vector<std::pair<std::string, std::vector<double>>>& rows, const PlannerImportOptions& o,
             const PlannerImportStats& st) {
  NAVI_ASSIGN_OR_RETURN(const shard::DeclaredSchema* declared, shard::FindDeclaredSchema("predictions"));
  shard::Schema schema = declared->ToSchema();
  shard::ShardMetadata meta = declared->BaseMetadata("eval-l2 import");
  nlohmann::ordered_json params;
  params["source"] = o.input_path;
  params["frame"] = o.frame == PlannerFrame::kEgo ? "ego" : o.frame == PlannerFrame::kNuScenes ? "nuscenes" : "global";
  params["k"] = st.k;
  params["waypoints"] = st.waypoints;
  meta.params_json = ParamsJsonText(params);
  NAVI_ASSIGN_OR_RETURN(const std::string input_hash, HashFile(o.input_path));
  meta.input_hashes = {{"planner", input_hash}};
  meta.StampOnto(&schema);
  NAVI_ASSIGN_OR_RETURN(auto writer, shard::ShardWriter::Open(o.out_path, schema));
  auto& token = writer->column<shard::StringBuilder>("token");
  auto& wp = writer->column<shard::ListBuilder>("waypoints");
  auto& cand = wp.child_as<shard::FixedSizeListBuilder>();
  for (const auto& [t, xy] : rows) {
    NAVI_RETURN_IF_ERROR(token.Append(t));
    wp.Append();
    for (size_t c = 0; c < xy.size() / kValuesPerCandidate; ++c) cand.AppendValues(xy.data() + c * kValuesPerCandidate);
    NAVI_RETURN_IF_ERROR(writer->EndRows(1));
  }
  return writer->Finish();
}

void LogOutcome(const PlannerImportOptions& o, const PlannerImportStats& st) {
  if (st.not_in_clips > 0) {
    log::Warn("{}: {} of its {} rows are for tokens that are not clips of {}, left out: {}{}", o.input_path,
              st.not_in_clips, st.rows_read, o.clips_path, fmt::join(st.not_in_clips_examples, ", "),
              st.not_in_clips > 5 ? ", ..." : "");
  }
  if (st.moving > 0 && 2 * st.moving_backwards > st.moving) {
    log::Warn("{}: on {} of the {} clips where the truth moves, the first predicted waypoint points more than 60 "
              "degrees away from the truth's: is the frame right? (--frame ego: x forward, y left; nuscenes: x right, "
              "y forward; global: world coordinates)",
              o.input_path, st.moving_backwards, st.moving);
  }
  log::Info("{}: {} rows -> {}: K = {}, {} waypoints ({} s)", o.input_path, st.rows_written, o.out_path, st.k,
            st.waypoints, st.waypoints / 2);
}

}  // namespace

Result<PlannerFormat> ParsePlannerFormat(std::string_view text) {
  if (text == "auto") return PlannerFormat::kAuto;
  if (text == "jsonl") return PlannerFormat::kJsonl;
  if (text == "csv") return PlannerFormat::kCsv;
  if (text == "paper") return PlannerFormat::kPaper;
  return Status::InvalidArgument("--format '{}': expected auto, jsonl, csv or paper", text);
}

Result<PlannerFrame> ParsePlannerFrame(std::string_view text) {
  if (text == "ego") return PlannerFrame::kEgo;
  if (text == "nuscenes") return PlannerFrame::kNuScenes;
  if (text == "global") return PlannerFrame::kGlobal;
  return Status::InvalidArgument("--frame '{}': expected ego, nuscenes or global", text);
}

Status PlannerImportOptions::Check() const {
  if (input_path.empty()) return Status::InvalidArgument("import: give the predictions file");
  if (out_path.empty()) return Status::InvalidArgument("import: --out is required");
  if (format == PlannerFormat::kPaper) {
    if (frame != PlannerFrame::kEgo) return Status::InvalidArgument("import: --frame does not apply to --format paper");
    return Status::Ok();
  }
  if (clips_path.empty()) return Status::InvalidArgument("import: --clips is required (rows are matched to its tokens)");
  return Status::Ok();
}

Status ImportPlanner(const PlannerImportOptions& options, PlannerImportStats* stats_out) {
  NAVI_RETURN_IF_ERROR(options.Check());
  PlannerImportOptions o = options;
  if (o.format == PlannerFormat::kAuto) {
    o.format = std::filesystem::path(o.input_path).extension() == ".csv" ? PlannerFormat::kCsv : PlannerFormat::kJsonl;
  }
  if (o.format == PlannerFormat::kPaper) {
    PaperImportOptions p;
    p.input_path = o.input_path;
    p.out_path = o.out_path;
    return ImportPaperLayout(p);
  }
  NAVI_ASSIGN_OR_RETURN(const auto refs, ReadClipRefs(o.clips_path));
  NAVI_ASSIGN_OR_RETURN(const std::vector<PlannerRow> rows,
                        o.format == PlannerFormat::kCsv ? ReadPlannerCsv(o.input_path) : ReadPlannerJsonl(o.input_path));
  PlannerImportStats st;
  st.rows_read = static_cast<int64_t>(rows.size());
  st.k = static_cast<int>(rows.front().candidates.size());
  st.waypoints = static_cast<int>(rows.front().candidates.front().size() / 2);
  std::unordered_map<std::string, int64_t> line_of;
  std::vector<std::pair<std::string, std::vector<double>>> out;
  for (const PlannerRow& r : rows) {
    if (auto [it, added] = line_of.emplace(r.token, r.line); !added) {
      return Status::InvalidData("{}:{}: token {} again (line {}): one row per clip", o.input_path, r.line, r.token,
                                 it->second);
    }
    auto ref = refs.find(r.token);
    if (ref == refs.end()) {
      if (st.not_in_clips_examples.size() < 5) st.not_in_clips_examples.push_back(r.token);
      ++st.not_in_clips;
      continue;
    }
    NAVI_ASSIGN_OR_RETURN(std::vector<double> xy, Candidates(r, ref->second, o));
    CountDirection(ref->second, xy, &st);
    out.emplace_back(r.token, std::move(xy));
  }
  st.rows_written = static_cast<int64_t>(out.size());
  LogOutcome(o, st);
  if (out.empty()) {
    return Status::InvalidData("{}: none of its {} rows is a clip of {} (e.g. {}): nothing to score", o.input_path,
                               st.rows_read, o.clips_path, st.not_in_clips_examples.front());
  }
  NAVI_RETURN_IF_ERROR(Write(out, o, st));
  if (stats_out) *stats_out = st;
  return Status::Ok();
}

}  // namespace navidrive::eval
