// The report's figures: L2 against the horizon, per command, and a few sample clips (bird's-eye
// view, CAM_FRONT overlay where the images are, one glTF 3D view).
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <optional>

#include <fmt/core.h>

#include "eval/internal/report_text.h"
#include "eval/internal/report_writers.h"
#include "util/logging.h"
#include "viz/gltf.h"
#include "viz/plot.h"

namespace navidrive::eval {

namespace {

namespace fs = std::filesystem;

std::string OutPath(const EvalOptions& o, const std::string& file) { return (fs::path(o.out_dir) / file).string(); }

std::string SeriesName(const Entry& e) { return e.name + " (" + e.selection_label + ")"; }

Result<Figure> WriteHorizonPlot(const ReportModel& model, const EvalOptions& o) {
  std::vector<viz::Series> series;
  for (const Entry& e : model.entries) {
    if (e.summary.n == 0) continue;
    viz::Series s;
    s.name = SeriesName(e);
    std::array<double, kNumFuture> sum{};
    for (const ClipScore& c : e.scores) {
      for (int i = 0; i < kNumFuture; ++i) sum[i] += c.l2_m[i];
    }
    for (int i = 0; i < kNumFuture; ++i) {
      s.x.push_back(kStepS * (i + 1));
      s.y.push_back(sum[i] / static_cast<double>(e.scores.size()));
    }
    series.push_back(std::move(s));
  }
  NAVI_RETURN_IF_ERROR(viz::WriteLinePlot(OutPath(o, "l2_vs_horizon.png"), "Mean L2 at each waypoint (at-time convention)",
                                     "t (s)", "L2 (m)", series));
  return Figure{"l2_vs_horizon.png", "L2 vs horizon",
                "Mean L2 error at each waypoint (at-time), per model entry and selection."};
}

Result<Figure> WritePerCommandPlot(const ReportModel& model, const EvalOptions& o) {
  std::map<std::string, int> all;
  for (size_t h : model.headline) {
    for (const auto& [command, unused] : model.entries[h].per_command) all[command] += 1;
  }
  std::vector<std::string> commands;
  for (const auto& [command, unused] : all) commands.push_back(command);
  std::vector<std::string> names;
  std::vector<std::vector<double>> values;
  for (size_t h : model.headline) {
    const Entry& e = model.entries[h];
    names.push_back(SeriesName(e));
    std::vector<double> row;
    for (const std::string& c : commands) {
      auto it = e.per_command.find(c);
      row.push_back(it == e.per_command.end() ? NAN : it->second.summary.mean[kAtTimeAvg]);
    }
    values.push_back(std::move(row));
  }
  NAVI_RETURN_IF_ERROR(viz::WriteBarChart(OutPath(o, "per_command.png"), "At-time Avg. L2 (1/2/3 s) per command", "L2 (m)",
                                     commands, names, values));
  return Figure{"per_command.png", "per command", "Mean of at-time L2 at 1/2/3 s per high-level command."};
}

// Indices into `focus`'s scored clips: the --sample-token clips, or num_samples spread over its
// ADE ranks (best, worst and between).
Result<std::vector<int64_t>> ChooseSamples(const Entry& focus, const ClipTable& clips, const EvalOptions& o) {
  std::vector<int64_t> picks;
  for (const std::string& t : o.sample_tokens) {
    auto it = clips.row_of_token.find(t);
    if (it == clips.row_of_token.end()) return Status::InvalidArgument("--sample-token {} is not in the clips", t);
    auto jt = focus.index_of_clip.find(it->second);
    if (jt == focus.index_of_clip.end()) return Status::InvalidArgument("--sample-token {} was not scored", t);
    picks.push_back(jt->second);
  }
  if (!o.sample_tokens.empty() || focus.scores.empty() || o.num_samples <= 0) return picks;
  std::vector<int64_t> order(focus.scores.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int64_t a, int64_t b) { return focus.scores[a].ade_m < focus.scores[b].ade_m; });
  const int n = std::min<int>(o.num_samples, static_cast<int>(order.size()));
  for (int s = 0; s < n; ++s) {
    const int64_t rank = n == 1 ? 0 : static_cast<int64_t>(std::llround(s * (order.size() - 1.0) / (n - 1)));
    if (picks.empty() || picks.back() != order[rank]) picks.push_back(order[rank]);
  }
  return picks;
}

// Every candidate of scored clip i (a baseline's one trajectory).
std::vector<std::vector<double>> CandidatesOf(const Entry& focus, int64_t i, const std::vector<PredictionSet>& sets) {
  std::vector<std::vector<double>> out;
  if (focus.pred_set < 0) {
    const double* p = focus.Trajectory(i, sets);
    out.emplace_back(p, p + kValuesPerCandidate);
    return out;
  }
  const PredictionSet& set = sets[focus.pred_set];
  const int64_t pr = focus.pred_rows[i];
  for (int c = 0; c < set.num_candidates[pr]; ++c) {
    const double* p = set.candidates(pr) + static_cast<int64_t>(c) * kValuesPerCandidate;
    out.emplace_back(p, p + kValuesPerCandidate);
  }
  return out;
}

Result<Figure> WriteBev(const ReportModel& model, const Entry& focus, int64_t i, const std::string& tag,
                        const EvalOptions& o) {
  const ClipTable& clips = model.inputs.clips;
  const int64_t row = focus.clip_rows[i];
  const std::string& token = clips.tokens[row];
  const ClipScore& score = focus.scores[i];
  viz::BevScene scene;
  scene.title = fmt::format("{} ({}), clip {}", focus.name, focus.selection_label, ShortToken(token));
  scene.notes.push_back(fmt::format("scene {}  ADE {} m  FDE {} m  L2@3s {} m", clips.scene_names[row],
                                    Fmt(score.ade_m), Fmt(score.fde_m), Fmt(score.l2_m[5])));
  if (auto it = model.inputs.commands.find(token); it != model.inputs.commands.end()) {
    scene.notes.push_back("command: " + it->second);
  }
  scene.gt_xy.assign(clips.gt(row), clips.gt(row) + kValuesPerCandidate);
  scene.candidates = CandidatesOf(focus, i, model.inputs.sets);
  scene.selected = score.selected;
  if (clips.has_agents) {
    for (int64_t a = clips.agent_offsets[row]; a < clips.agent_offsets[row + 1]; ++a) {
      const AgentBox& ab = clips.agents[a];
      scene.agents.push_back({ab.box.cx, ab.box.cy, ab.box.length, ab.box.width, ab.box.yaw, ab.frame});
    }
  }
  const std::string file = "bev_" + tag + ".png";
  NAVI_RETURN_IF_ERROR(viz::WriteBevPlot(OutPath(o, file), scene));
  return Figure{file, "BEV " + token,
                fmt::format("Bird's-eye view of clip `{}`: ground truth (green), the {} candidates (blue; the scored "
                            "one bold), agents now (dark) and at future keyframes (light red).",
                            token, scene.candidates.size())};
}

// The CAM_FRONT overlay of scored clip i, or nothing when the clip has no readable image.
Result<std::optional<Figure>> WriteCamera(const ReportModel& model, const Entry& focus, int64_t i,
                                          const std::string& tag, const EvalOptions& o) {
  const ClipTable& clips = model.inputs.clips;
  const int64_t row = focus.clip_rows[i];
  if (!clips.has_cameras || o.dataroot.empty() || clips.cam_front_path[row].empty()) {
    return std::optional<Figure>();
  }
  const std::string& token = clips.tokens[row];
  viz::CameraOverlay ov;
  ov.image_path = (fs::path(o.dataroot) / clips.cam_front_path[row]).string();
  ov.intrinsic = clips.cam_front_intrinsic.data() + row * 9;
  ov.extrinsic = clips.cam_front_extrinsic.data() + row * 7;
  ov.gt_xy.assign(clips.gt(row), clips.gt(row) + kValuesPerCandidate);
  const double* p = focus.Trajectory(i, model.inputs.sets);
  ov.pred_xy.assign(p, p + kValuesPerCandidate);
  ov.title = fmt::format("CAM_FRONT {}: {} ({})", ShortToken(token), focus.name, focus.selection_label);
  if (auto it = model.inputs.reasons.find(token); it != model.inputs.reasons.end()) ov.text = it->second;
  const std::string file = "cam_" + tag + ".png";
  const Status st = viz::WriteCameraOverlay(OutPath(o, file), ov);
  if (st.code() == StatusCode::kNotFound) {
    log::Info("no camera overlay for {}: {}", token, st.message());
    return std::optional<Figure>();
  }
  NAVI_RETURN_IF_ERROR(st);
  return std::optional<Figure>(Figure{
      file, "CAM_FRONT " + token,
      "CAM_FRONT with ground truth (green) and the scored trajectory (red) projected on the ground plane with the "
      "clip's calibration; the Navigator's reasoning beside it."});
}

Status WriteGlb(const ReportModel& model, const Entry& focus, int64_t i, const EvalOptions& o, FigureIndex* index) {
  const ClipTable& clips = model.inputs.clips;
  const int64_t row = focus.clip_rows[i];
  viz::GlbClip g;
  g.name = clips.tokens[row];
  g.gt_xy.assign(clips.gt(row), clips.gt(row) + kValuesPerCandidate);
  g.candidates = CandidatesOf(focus, i, model.inputs.sets);
  g.selected = focus.scores[i].selected;
  g.future_agents = true;
  if (clips.has_agents) {
    for (int64_t a = clips.agent_offsets[row]; a < clips.agent_offsets[row + 1]; ++a) {
      const AgentBox& ab = clips.agents[a];
      g.agents.push_back({ab.box.cx, ab.box.cy, ab.z, ab.box.length, ab.box.width, ab.height, ab.box.yaw, ab.frame});
    }
  }
  const std::string file = "clip_" + ShortToken(g.name) + ".glb";
  NAVI_RETURN_IF_ERROR(viz::ExportClipGlb(OutPath(o, file), g));
  index->glb_file = file;
  index->glb_clip = g.name;
  return Status::Ok();
}

// The sample clips of the first entry (a model's when there is one), then its first sample in 3D.
Status WriteSamples(const ReportModel& model, const EvalOptions& o, FigureIndex* index) {
  const Entry& focus = model.entries.front();
  NAVI_ASSIGN_OR_RETURN(const std::vector<int64_t> picks, ChooseSamples(focus, model.inputs.clips, o));
  int64_t overlays = 0;
  for (size_t s = 0; s < picks.size(); ++s) {
    const std::string tag = fmt::format("{}_{}", s, ShortToken(model.inputs.clips.tokens[focus.clip_rows[picks[s]]]));
    FigureBlock block;
    block.is_sample = true;
    NAVI_ASSIGN_OR_RETURN(Figure bev, WriteBev(model, focus, picks[s], tag, o));
    block.figures.push_back(std::move(bev));
    NAVI_ASSIGN_OR_RETURN(std::optional<Figure> cam, WriteCamera(model, focus, picks[s], tag, o));
    if (cam) {
      block.figures.push_back(std::move(*cam));
      ++overlays;
    }
    index->blocks.push_back(std::move(block));
  }
  if (!picks.empty()) NAVI_RETURN_IF_ERROR(WriteGlb(model, focus, picks.front(), o, index));
  log::Info("figures: {} samples, {} camera overlays", picks.size(), overlays);
  return Status::Ok();
}

}  // namespace

Result<FigureIndex> WriteFigures(const ReportModel& model, const EvalOptions& o) {
  FigureIndex index;
  if (!o.figures || model.entries.empty()) return index;
  NAVI_ASSIGN_OR_RETURN(Figure horizon, WriteHorizonPlot(model, o));
  index.blocks.push_back({{std::move(horizon)}, false});
  if (!model.inputs.commands.empty()) {
    NAVI_ASSIGN_OR_RETURN(Figure per_command, WritePerCommandPlot(model, o));
    index.blocks.push_back({{std::move(per_command)}, false});
  }
  NAVI_RETURN_IF_ERROR(WriteSamples(model, o, &index));
  return index;
}

}  // namespace navidrive::eval
