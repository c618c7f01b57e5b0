// action-fit: (acceleration, curvature) controls for every clip's future waypoints.
#include "action/action_fit.h"
#include "util/cli.h"

#include <cstdio>
#include <string>
#include <vector>

using namespace navidrive;

namespace {

// --mode NAME, turned into the enum as it is parsed.
void AddModeFlag(CLI::App* app, action::FitMode* mode) {
  std::vector<std::string> names;
  for (const auto& [name, m] : action::kFitModes) names.emplace_back(name);
  app->add_option_function<std::string>(
         "--mode",
         [mode](const std::string& name) {
           auto parsed = action::ParseFitMode(name);
           if (!parsed.ok()) throw CLI::ValidationError("--mode", parsed.status().message());
           *mode = *parsed;
         },
         "paper or consistent")
      ->default_str(action::FitModeName(*mode))
      ->check(CLI::IsMember(names));
}

}  // namespace

int main(int argc, char** argv) {
  cli::Tool tool("action-fit",
                 "Fit unicycle (acceleration, curvature) actions to each clip's 12 future waypoints.\n"
                 "  --mode consistent (default): 12 pairs from the current state that integrate back onto the waypoints\n"
                 "  --mode paper: NaviDriveVLM's released formulation (11 pairs), for comparison with the paper\n"
                 "Example:\n"
                 "  action-fit --clips clips.arrow --mode consistent --out actions.arrow");
  action::ActionFitOptions options;
  CLI::App& app = tool.app();
  app.add_option("--clips", options.clips_path, "Clips shard");
  app.add_option("--out", options.out_path, "Actions shard to write");
  AddModeFlag(&app, &options.mode);
  app.add_option("--lambda-jerk", options.lambda_jerk, "Penalty on squared differences of consecutive accelerations")
      ->capture_default_str();
  app.add_option("--lambda-curvature-rate", options.lambda_curvature_rate,
                 "Penalty on squared differences of consecutive curvatures")
      ->capture_default_str();
  app.add_flag("--strict", options.strict, "Fail on the first row that cannot be fitted instead of marking it");
  cli::Tool::AddShardFlag(&app, &options.shard);
  tool.SetMainBody([&]() { return action::RunActionFit(options); });

  action::TimeOptions time_options;
  CLI::App* time_cmd = tool.AddSubcommand(
      "time", "Windows/s of the fit alone (all rows in memory first, nothing written)", [&]() -> Status {
        NAVI_ASSIGN_OR_RETURN(const std::string text, action::RunTime(time_options));
        std::fputs(text.c_str(), stdout);
        return Status::Ok();
      });
  time_cmd->add_option("--clips", time_options.clips_path, "Clips shard")->required();
  AddModeFlag(time_cmd, &time_options.mode);
  time_cmd->add_option("--repeat", time_options.repeat, "Timed passes over all windows")->capture_default_str();
  time_cmd->add_flag("--past", time_options.past, "Fit the past actions too");

  action::IntegrateOptions integrate;
  CLI::App* integrate_cmd = tool.AddSubcommand(
      "integrate", "Integrate actions back into waypoints (a predictions shard, one candidate per clip)",
      [&]() { return action::RunIntegrate(integrate); });
  integrate_cmd->add_option("--actions", integrate.actions_path, "Actions shard")->required();
  integrate_cmd->add_option("--clips", integrate.clips_path, "Clips shard (current speed)")->required();
  integrate_cmd->add_option("--out", integrate.out_path, "Predictions shard to write")->required();

  action::ReportOptions report;
  CLI::App* report_cmd = tool.AddSubcommand(
      "report", "Print the round-trip error distribution (mean, p50, p90, max) and smoothness", [&]() -> Status {
        NAVI_ASSIGN_OR_RETURN(const std::string text, action::RunReport(report));
        std::fputs(text.c_str(), stdout);
        return Status::Ok();
      });
  report_cmd->add_option("--actions", report.actions_path, "Actions shard")->required();
  return tool.Run(argc, argv);
}
