// eval-l2: open-loop L2 (every published convention, min-of-K and single), collision rate,
// breakdowns with confidence intervals and a visual report; import of the paper's inference layout.
#include <cstdio>

#include "eval/paper_import.h"
#include "eval/planner_import.h"
#include "eval/report.h"
#include "util/cli.h"
#include "util/file.h"

using namespace navidrive;

namespace {

void AddImportPaper(cli::Tool& tool, eval::PaperImportOptions* io) {
  CLI::App* imp = tool.AddSubcommand(
      "import-paper", "The NaviDriveVLM code's inference JSONL (gt_waypoints, pred_waypoints [6][N][2]) -> shards",
      [io]() -> Status {
        NAVI_RETURN_IF_ERROR(io->Check());
        NAVI_RETURN_IF_ERROR(CheckOutputsDistinct({{"--out", io->out_path}, {"--clips-out", io->clips_out_path}},
                                             {{"file", io->input_path}}));
        return eval::ImportPaperLayout(*io);
      });
  imp->add_option("file", io->input_path, "Inference JSONL")->required();
  imp->add_option("--out", io->out_path, "Predictions shard to write")->required();
  imp->add_option("--clips-out", io->clips_out_path, "Also write a clips shard from the lines' gt_waypoints");
  imp->add_option("--scene-name", io->scene_name, "scene_name of the written clips")->capture_default_str();
}

void AddImport(cli::Tool& tool, eval::PlannerImportOptions* io, std::string* format, std::string* frame) {
  CLI::App* imp = tool.AddSubcommand(
      "import",
      "Another planner's predictions (JSON Lines, CSV, or the NaviDriveVLM inference layout) -> a predictions shard "
      "keyed by the clips' sample tokens: one or K candidates of 6 (3 s) or 12 (6 s) waypoints at 2 Hz. "
      "Layouts and frames: docs/eval.md#evaluate-your-planner",
      [io, format, frame]() -> Status {
        NAVI_ASSIGN_OR_RETURN(io->format, eval::ParsePlannerFormat(*format));
        NAVI_ASSIGN_OR_RETURN(io->frame, eval::ParsePlannerFrame(*frame));
        NAVI_RETURN_IF_ERROR(io->Check());
        NAVI_RETURN_IF_ERROR(CheckOutputsDistinct({{"--out", io->out_path}},
                                                  {{"file", io->input_path}, {"--clips", io->clips_path}}));
        return eval::ImportPlanner(*io);
      });
  imp->add_option("file", io->input_path, "Predictions file")->required();
  imp->add_option("--clips", io->clips_path, "Clips shard whose tokens the rows name (not needed for --format paper)");
  imp->add_option("--out", io->out_path, "Predictions shard to write")->required();
  imp->add_option("--format", *format,
                  "jsonl ({\"token\", \"waypoints\": [[x, y], ...] or K of them, \"scores\"}), csv (token, step, "
                  "x, y[, candidate, score]), paper, or auto (by extension)")
      ->capture_default_str();
  imp->add_option("--frame", *frame,
                  "ego (x forward, y left: the clips' frame), nuscenes (x right, y forward: UniAD / VAD plans) or "
                  "global (world coordinates; the clips' ego_pose_world)")
      ->capture_default_str();
}

// The report directory replaces what was there: no input may be in it.
Status CheckReportPaths(const eval::EvalOptions& o) {
  std::vector<FlagPath> inputs = {{"--clips", o.clips_path}, {"--commands", o.commands_path},
                                  {"--reasons", o.reasons_path}};
  for (const std::string& p : o.predictions_paths) inputs.push_back({"--predictions", p});
  return CheckOutputsDistinct({{"--out", o.out_dir, true}}, inputs);
}

}  // namespace

int main(int argc, char** argv) {
  cli::Tool tool("eval-l2",
                 "Score prediction shards (and the built-in baselines cv, ca_yr) against a clips shard; write "
                 "REPORT_DIR/metrics.json, report.json, report.md, per_clip.arrow, PNG figures, a .glb and index.html.\n"
                 "The ground truth is the future keyframes' poses, which nuScenes takes every 0.45-0.55 s. When the "
                 "clips carry keyframe_time_s (nusc-slice writes it), report.md and report.json also score every entry "
                 "against the truth re-timed to the nominal 0.5 s grid: the difference is the part of the error that "
                 "is keyframe timing. metrics.json keeps the keyframe truth, as the paper scores it.\n"
                 "Examples:\n"
                 "  eval-l2 --clips clips.arrow --predictions predictions.arrow --out report/\n"
                 "  eval-l2 --clips clips.arrow --baseline cv --out report/          # baselines only\n"
                 "  eval-l2 --clips C --predictions a.arrow --predictions b.arrow --commands commands.arrow --out R\n"
                 "  eval-l2 import plans.jsonl --clips clips.arrow --out predictions.arrow   # your planner's output\n"
                 "  eval-l2 import-paper results/inference/run.jsonl --out predictions.arrow --clips-out clips.arrow");
  eval::EvalOptions o;
  std::vector<std::string> baselines;
  std::string min_by = "ade";
  CLI::App& app = tool.app();
  app.add_option("--clips", o.clips_path, "Clips shard (ground truth, ego state, agents, cameras)");
  app.add_option("--predictions", o.predictions_paths, "Predictions shard (repeatable)");
  app.add_option("--name", o.names, "Model name for each --predictions (default: the file's stem)");
  app.add_option("--baseline", baselines, "Built-in baseline: cv, ca_yr or none (repeatable; default: cv and ca_yr)");
  app.add_option("--commands", o.commands_path, "Commands shard: per-command breakdown");
  app.add_option("--reasons", o.reasons_path, "Reasons shard: text beside the camera overlays");
  app.add_option("--dataroot", o.dataroot, "nuScenes dataroot holding the clips' image_paths (camera overlays)");
  app.add_option("--out", o.out_dir, "Report directory");
  app.add_option("--min-by", min_by, "Min-of-K rule: ade (the paper's code) or fde")->capture_default_str();
  app.add_option("--k", o.k, "Score the first K candidates of each row (0: all)")->capture_default_str();
  app.add_flag("--drop-invalid-candidates", o.drop_invalid_candidates,
               "Score a row on its usable candidates instead of excluding it when one is unusable");
  app.add_option("--failure-threshold-m", o.failure_threshold_m, "Failure: L2 at 6 s above this")->capture_default_str();
  app.add_option("--max-speed-mps", o.plausible.max_speed_mps,
                 "A clip whose speed is over this is excluded from the baselines (a corrupt value)")
      ->capture_default_str();
  app.add_option("--max-accel-mps2", o.plausible.max_accel_mps2, "The same for either acceleration component")
      ->capture_default_str();
  app.add_option("--bootstrap", o.bootstrap_resamples, "Bootstrap resamples for the 95 % CIs and paired p-values")
      ->capture_default_str();
  app.add_option("--seed", o.seed, "Bootstrap seed")->capture_default_str();
  app.add_option("--samples", o.num_samples, "BEV / camera figures (clips spread over the ADE ranks)")
      ->capture_default_str();
  app.add_option("--sample-token", o.sample_tokens, "Draw these clips instead (repeatable)");
  bool no_figures = false;
  app.add_flag("--no-figures", no_figures, "Skip the PNG figures and the .glb");
  app.add_flag("--summary", o.summary,
               "Print a short summary to stdout: at-time and averaged L2 per entry, the sanity verdict, index.html");
  tool.SetMainBody([&]() -> Status {
    if (!baselines.empty()) {
      NAVI_ASSIGN_OR_RETURN(o.baselines, eval::ParseBaselines(baselines));
    }
    NAVI_ASSIGN_OR_RETURN(o.min_by, eval::ParseMinRule(min_by));
    o.figures = !no_figures;
    NAVI_RETURN_IF_ERROR(o.Check());
    NAVI_RETURN_IF_ERROR(CheckReportPaths(o));
    eval::EvalResult result;
    NAVI_RETURN_IF_ERROR(eval::RunEval(o, &result));
    std::fputs(result.summary.c_str(), stdout);
    return Status::Ok();
  });

  eval::PaperImportOptions io;
  AddImportPaper(tool, &io);
  eval::PlannerImportOptions pio;
  std::string import_format = "auto", import_frame = "ego";
  AddImport(tool, &pio, &import_format, &import_frame);
  return tool.Run(argc, argv);
}
