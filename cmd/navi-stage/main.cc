// navi-stage: run one pipeline stage unless its manifest says it is up to date.
#include <cstdio>

#include "pipeline/stage.h"
#include "util/cli.h"

using namespace navidrive;

int main(int argc, char** argv) {
  cli::Tool tool("navi-stage",
                 "Run one pipeline stage, or skip it when nothing it depends on changed. The stage's manifest records "
                 "the command, the tool binary's hash and the content hashes of inputs and outputs; the command "
                 "reruns only when one of those changed (touching a file changes nothing). The make DAGs in "
                 "pipelines/ wrap every stage in it.\n"
                 "Example:\n"
                 "  navi-stage --name label --manifest out/commands.manifest.json --in out/clips.arrow \\\n"
                 "      --out out/commands.arrow -- command-labeler --clips out/clips.arrow --out out/commands.arrow");
  tool.set_log_effective_options(false);
  pipeline::StageSpec spec;
  auto& app = tool.app();
  app.add_option("--name", spec.name, "Stage name for logs")->capture_default_str();
  app.add_option("--manifest", spec.manifest_path, "Manifest file of this stage")->required();
  app.add_option("--in", spec.inputs, "An input file or directory (repeat)");
  app.add_option("--optional-in", spec.optional_inputs, "An input that may be absent, e.g. DATAROOT/can_bus (repeat)");
  app.add_option("--out", spec.outputs, "An output file or directory (repeat)")->required();
  app.add_flag("--force", spec.force, "Run even when up to date");
  bool no_wait = false;
  app.add_flag("--no-wait", no_wait,
               "When another navi-stage runs this stage (the same --manifest), fail at once naming its pid instead of "
               "waiting for it");
  // The Slurm executor (pipelines/slurm.mk) asks this on the submit host, so that a stage which is
  // up to date is never submitted.
  bool check_only = false;
  app.add_flag("--check", check_only,
               "Run nothing: print why the stage would run (or \"up to date\") on stdout and exit 0 when it is up to "
               "date, 3 when it would run");
  app.add_option("command", spec.command, "The command to run, after --")->required();
  app.positionals_at_end();
  int exit_code = 0;
  constexpr int kWouldRun = 3;
  tool.SetMainBody([&]() -> Status {
    if (spec.name.empty() && !spec.command.empty()) spec.name = spec.command[0];
    spec.wait = !no_wait;
    NAVI_RETURN_IF_ERROR(spec.Check());
    if (check_only) {
      std::string reason;
      NAVI_ASSIGN_OR_RETURN(const bool fresh, pipeline::IsUpToDate(spec, &reason));
      std::printf("%s\n", spec.force ? "forced" : reason.c_str());
      if (spec.force || !fresh) exit_code = kWouldRun;
      return Status::Ok();
    }
    pipeline::StageResult result;
    Status st = pipeline::RunStage(spec, &result);
    exit_code = result.exit_code;
    return st;
  });
  const int rc = tool.Run(argc, argv);
  if (rc == 0 && check_only) return exit_code;
  // A failed command is exit 1 with its code or signal spelled out in the message: passing the code
  // through would let 2 read as a usage error of navi-stage and 3 as --check's "would run".
  return rc;
}
