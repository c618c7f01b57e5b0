// command-labeler: clips shard -> commands shard (six high-level commands), histogram on stderr.
#include "command/labeler.h"
#include "util/cli.h"
#include "util/file.h"

using namespace navidrive;

int main(int argc, char** argv) {
  cli::Tool tool("command-labeler",
                 "Label each clip with one of Hard_Left, Slight_Left, Keep_Straight, Slight_Right, Hard_Right, "
                 "Decelerate_Stop.\n"
                 "  --source endpoint (the paper's rule, from the ground-truth 6 s waypoint: leaks the answer)\n"
                 "  --source past-heading (the last second of the past trajectory extrapolated to 6 s: no leak)\n"
                 "Example: command-labeler --clips clips.arrow --out commands.arrow");
  command::LabelerOptions o;
  std::string source = "endpoint";
  CLI::App& app = tool.app();
  app.add_option("--clips", o.clips_path, "Clips shard")->required();
  app.add_option("--out", o.out_path, "Commands shard to write")->required();
  app.add_option("--source", source, "endpoint or past-heading")->capture_default_str();
  app.add_option("--stop-x-m", o.thresholds.stop_x_m, "x <= this: Decelerate_Stop")->capture_default_str();
  app.add_option("--slight-y-m", o.thresholds.slight_y_m, "|y| <= this: Keep_Straight")->capture_default_str();
  app.add_option("--hard-y-m", o.thresholds.hard_y_m, "|y| > this: Hard_Left / Hard_Right")->capture_default_str();
  app.add_option("--round-decimals", o.thresholds.round_decimals,
                 "Round the endpoint as the released records do (-1: exact values)")
      ->capture_default_str();
  tool.SetMainBody([&]() -> Status {
    NAVI_ASSIGN_OR_RETURN(o.source, command::ParseSource(source));
    NAVI_RETURN_IF_ERROR(CheckOutputsDistinct({{"--out", o.out_path}}, {{"--clips", o.clips_path}}));
    return command::RunLabeler(o);
  });
  return tool.Run(argc, argv);
}
