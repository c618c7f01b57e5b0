// navi-gen: the Navigator stage — clips shard -> reasons shard (Perception / Action / Reasoning).
#include <cstdio>
#include <string>
#include <vector>

#include "navi/generate.h"
#include "navi/registry.h"
#include "navi/score.h"
#include "util/cli.h"

using namespace navidrive;

namespace {

std::string Description() {
  std::string d = "Write the Navigator's scene reasoning (Perception / Action / Reasoning) for every clip.\n";
  for (const navi::NavigatorEntry& e : navi::Navigators()) {
    d += "  --backend " + std::string(e.name) + ": " + std::string(e.help) + "\n";
  }
  return d +
         "Examples:\n"
         "  navi-gen --clips clips.arrow --out reasons.arrow\n"
         "  navi-gen --clips clips.arrow --backend replay --replay nuscenes_reasons_mini_Qwen_8B.jsonl --out reasons.arrow\n"
         "  navi-gen --clips clips.arrow --dataroot /data/nuscenes --backend openai --endpoint http://localhost:8000/v1 \\\n"
         "           --model Qwen/Qwen3-VL-8B-Instruct --concurrency 16 --out reasons.arrow\n"
         "  navi-gen score --reasons reasons.arrow --commands commands.arrow";
}

// --backend NAME, turned into the enum as it is parsed; the registry names the choices.
void AddBackendFlag(CLI::App& app, navi::NaviGenOptions* o) {
  std::vector<std::string> names;
  for (const navi::NavigatorEntry& e : navi::Navigators()) names.emplace_back(e.name);
  app.add_option_function<std::string>(
         "--backend",
         [o](const std::string& name) {
           auto backend = navi::ParseBackend(name);
           if (!backend.ok()) throw CLI::ValidationError("--backend", backend.status().message());
           o->backend = *backend;
         },
         navi::BackendNameList())
      ->default_str(std::string(navi::BackendName(o->backend)))
      ->check(CLI::IsMember(names));
}

// The flags each backend added, to refuse those of a backend other than the chosen one.
using BackendFlags = std::vector<std::pair<navi::Backend, std::vector<const CLI::Option*>>>;

// A flag of another backend (--samples with --backend grounded) is a usage error, not ignored.
Status CheckBackendFlags(const BackendFlags& flags, navi::Backend chosen) {
  for (const auto& [backend, options] : flags) {
    if (backend == chosen) continue;
    for (const CLI::Option* opt : options) {
      if (opt->count() == 0) continue;
      return Status::InvalidArgument("{} is a flag of --backend {}; this run's backend is {} (drop {}, or give "
                                     "--backend {})",
                                     opt->get_name(), navi::BackendName(backend), navi::BackendName(chosen),
                                     opt->get_name(), navi::BackendName(backend));
    }
  }
  return Status::Ok();
}

void AddGenerateFlags(CLI::App& app, navi::NaviGenOptions* o, BackendFlags* backend_flags) {
  app.add_option("--clips", o->clips_path, "Clips shard");
  app.add_option("--commands", o->commands_path,
                 "Commands shard for the prompt's route instruction (default: the endpoint rule on wp_future)")
      ;
  app.add_option("--out", o->out_path, "Reasons shard to write");
  AddBackendFlag(app, o);
  app.add_option("--dataroot", o->dataroot, "nuScenes dataroot the clips' image paths are relative to");
  for (const navi::NavigatorEntry& e : navi::Navigators()) {
    if (!e.add_flags) continue;
    const size_t before = app.get_options().size();
    e.add_flags(&app, o);
    const auto all = app.get_options();
    backend_flags->emplace_back(e.backend, std::vector<const CLI::Option*>(all.begin() + before, all.end()));
  }
  app.add_flag("--strict", o->strict, "Fail (writing nothing) when any clip has an error instead of marking it");
  cli::Tool::AddShardFlag(&app, &o->shard);
}

}  // namespace

int main(int argc, char** argv) {
  cli::Tool tool("navi-gen", Description());
  navi::NaviGenOptions o;
  BackendFlags backend_flags;
  AddGenerateFlags(tool.app(), &o, &backend_flags);
  tool.SetMainBody([&]() -> Status {
    NAVI_RETURN_IF_ERROR(CheckBackendFlags(backend_flags, o.backend));
    return navi::RunNaviGen(o);
  });

  navi::ScoreOptions score;
  CLI::App* score_cmd = tool.AddSubcommand(
      "score", "Agreement of the Navigator's Action with the ground-truth motion (the command), with a confusion matrix",
      [&]() -> Status {
        NAVI_ASSIGN_OR_RETURN(const navi::ScoreReport report, navi::RunScore(score));
        std::fputs(report.ToText().c_str(), stdout);
        return Status::Ok();
      });
  score_cmd->add_option("--reasons", score.reasons_path, "Reasons shard")->required();
  score_cmd->add_option("--commands", score.commands_path, "Commands shard")->required();
  score_cmd->add_option("--json", score.json_out, "Also write the report as JSON here");
  return tool.Run(argc, argv);
}
