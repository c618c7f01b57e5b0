// nusc-slice: nuScenes v1.0 dataroot -> clips shard (8 s windows), optionally also the paper's
// released JSON Lines layout; `import-navidrive` turns such a JSONL file into our shards.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "clip/slicer.h"
#include "command/labeler.h"
#include "nusc/splits.h"
#include "release/navidrive_jsonl.h"
#include "release/slice.h"
#include "util/cli.h"
#include "util/file.h"

using namespace navidrive;

namespace {

// Slicing the trainval train split faults in ~2 GB of fresh heap (table rows, simdjson's index,
// and the clip batch, whose column buffers grow by doubling): ~500 k page faults, a third of the
// CPU time. With transparent huge pages in `madvise` mode (the Debian default), glibc's
// `glibc.malloc.hugetlb=1` tunable makes malloc ask for 2 MiB pages and cuts the faults ~10x;
// `mmap_max=0` with a high `trim_threshold` keeps freed blocks (a column's buffer before it grew)
// in the heap for the next ones instead of unmapping them, so fewer fresh pages are zeroed. glibc
// reads tunables only at startup, so the tool re-executes itself once with them set. Any
// glibc.malloc.hugetlb in GLIBC_TUNABLES (e.g. =0) keeps the process as started.
void ReexecWithMallocTunables(char** argv) {
  const char* env = std::getenv("GLIBC_TUNABLES");
  const bool had = env != nullptr;
  const std::string old = had ? env : "";
  if (old.find("glibc.malloc.hugetlb") != std::string::npos) return;
  const std::string ours = "glibc.malloc.hugetlb=1:glibc.malloc.mmap_max=0:glibc.malloc.trim_threshold=17179869184";
  const std::string value = old.empty() ? ours : old + ":" + ours;
  if (::setenv("GLIBC_TUNABLES", value.c_str(), 1) != 0) return;
  ::execv("/proc/self/exe", argv);  // returns only on failure: carry on without
  if (had) {
    ::setenv("GLIBC_TUNABLES", old.c_str(), 1);
  } else {
    ::unsetenv("GLIBC_TUNABLES");
  }
}

struct SliceFlags {
  clip::SliceOptions o;
  std::string ego_state = "auto";
  std::string protocol = "window";
  std::string navidrive_jsonl;
};

Status RunSlice(SliceFlags& f) {
  NAVI_ASSIGN_OR_RETURN(f.o.ego_state, clip::ParseEgoStateMode(f.ego_state));
  NAVI_ASSIGN_OR_RETURN(f.o.protocol, clip::ParseSliceProtocol(f.protocol));
  if (f.o.protocol == clip::SliceProtocol::kKeyframe && !f.navidrive_jsonl.empty()) {
    return Status::InvalidArgument("--navidrive-jsonl writes 6 s records: it takes --protocol window");
  }
  NAVI_RETURN_IF_ERROR(CheckOutputsDistinct({{"--out", f.o.out_path}, {"--navidrive-jsonl", f.navidrive_jsonl}}, {}));
  return release::SliceWithRecords(f.o, f.navidrive_jsonl);
}

void AddSliceFlags(CLI::App* app, SliceFlags* f) {
  app->add_option("--dataroot", f->o.dataroot, "nuScenes dataroot (holds VERSION/ and can_bus/)");
  app->add_option("--version", f->o.version, "Table folder, e.g. v1.0-trainval or v1.0-mini")->capture_default_str();
  app->add_option("--split", f->o.split, "Official split: train, val, mini_train, mini_val (default: every scene)");
  app->add_option("--scenes", f->o.scenes, "Scene names instead of a split")->delimiter(',');
  app->add_option("--out", f->o.out_path, "Clips shard to write");
  app->add_option("--navidrive-jsonl", f->navidrive_jsonl, "Also write the paper's released record layout here");
  app->add_option("--protocol", f->protocol,
                  "window: every 8 s window (4 past, 12 future keyframes). keyframe: the nuScenes planning tables' "
                  "protocol (UniAD, VAD, ST-P3): one clip per keyframe sample with up to 3 s of future and a "
                  "keyframe_valid mask, for eval-l2 only (docs/eval.md)")
      ->capture_default_str()
      ->check(CLI::IsMember({"window", "keyframe"}));
  app->add_option("--ego-state", f->ego_state,
                  "auto (CAN bus where present, else ego-pose differences), can_bus (required; drops the CAN "
                  "blacklist) or ego_pose")
      ->capture_default_str();
  app->add_option("--max-can-gap-s", f->o.max_can_gap_s, "Largest keyframe-to-CAN-message gap")->capture_default_str();
  app->add_flag("--exclude-can-blacklist", f->o.exclude_can_blacklist,
                "Drop scenes 161-168, 170-176, 309-314 and 419 (as the paper's loader) in any ego-state mode");
  app->add_option("--max-heading-step", f->o.max_heading_step_rad,
                  "Largest ego heading change (rad) between consecutive keyframes a car can make; windows spanning "
                  "a larger one (a pose flip) are counted and their scenes named (0: no check)")
      ->capture_default_str();
  app->add_flag("--drop-heading-jumps", f->o.drop_heading_jumps,
                "Leave out the windows spanning such a heading jump (their frame, waypoints and yaw rate are wrong)");
  app->add_flag("!--no-agents", f->o.agents, "Leave the agents column empty (skips the annotation tables)");
  app->add_option("--agent-radius-m", f->o.agent_radius_m, "Agents within this distance")->capture_default_str();
  app->add_option("--min-visibility", f->o.min_visibility, "Agents with at least this visibility level (1-4)")
      ->capture_default_str();
  app->add_option("--max-speed-mps", f->o.plausible.max_speed_mps,
                  "A window whose ego speed is over this is left out, counted and named (a corrupt CAN message)")
      ->capture_default_str();
  app->add_option("--max-accel-mps2", f->o.plausible.max_accel_mps2, "The same for either acceleration component")
      ->capture_default_str();
  app->add_option("--max-waypoint-step-m", f->o.plausible.max_step_m,
                  "The same for a step between waypoints 0.5 s apart (a pose that teleports)")
      ->capture_default_str();
  app->add_option("--sample-tokens", f->o.sample_tokens_path,
                  "Only the windows whose current keyframe's sample token this file lists (one per line; '#' "
                  "comments), e.g. a benchmark's samples or nusc-synth's traffic_lights.csv events");
}

struct ImportFlags {
  release::ImportOptions o;
  std::string command_source = "endpoint", on_bad_reason = "error";
  double max_scene_gap_ms = 50;
};

Status RunImport(ImportFlags& f) {
  NAVI_ASSIGN_OR_RETURN(f.o.command_source, command::ParseSource(f.command_source));
  f.o.skip_bad_reason = f.on_bad_reason == "skip";
  f.o.max_scene_gap_us = static_cast<int64_t>(f.max_scene_gap_ms * 1000);
  std::vector<FlagPath> outputs;
  for (const char* name : {"clips.arrow", "commands.arrow", "reasons.arrow", "actions.arrow"}) {
    outputs.push_back({"--out", (std::filesystem::path(f.o.out_dir) / name).string()});
  }
  NAVI_RETURN_IF_ERROR(CheckOutputsDistinct(outputs, {{"jsonl", f.o.jsonl_path}}));
  return release::ImportNavidrive(f.o);
}

void AddImport(cli::Tool& tool, ImportFlags* f) {
  CLI::App* import_cmd = tool.AddSubcommand(
      "import-navidrive",
      "Released JSONL records (any of the paper's layouts) -> DIR/clips.arrow, commands.arrow, reasons.arrow, "
      "actions.arrow",
      [f]() { return RunImport(*f); });
  import_cmd->add_option("jsonl", f->o.jsonl_path, "Released records (JSON Lines)")->required();
  import_cmd->add_option("--out", f->o.out_dir, "Output directory")->required();
  import_cmd->add_option("--command-source", f->command_source,
                         "For records without a command: endpoint (the paper's rule, from the 6 s endpoint: it leaks "
                         "the future) or past-heading (from the past trajectory only)")
      ->capture_default_str()
      ->check(CLI::IsMember({"endpoint", "past-heading"}));
  import_cmd->add_option("--dataroot", f->o.dataroot,
                         "Name each record's scene from this dataroot: its sample token, else the keyframe nearest "
                         "its CAM_FRONT time (e.g. ../shared/data/nuscenes-traj-train)");
  import_cmd->add_option("--version", f->o.version, "The dataroot's table folder")->capture_default_str();
  import_cmd->add_option("--max-scene-gap-ms", f->max_scene_gap_ms,
                         "With --dataroot: the farthest a keyframe may be from a record's CAM_FRONT time")
      ->capture_default_str();
  import_cmd->add_option("--max-line-bytes", f->o.max_line_bytes,
                         "A longer line is counted unusable, not parsed (a corrupt file or one of another kind)")
      ->capture_default_str();
  import_cmd->add_option("--max-speed-mps", f->o.plausible.max_speed_mps,
                         "A record whose |vel_val| is over this is counted unusable (a corrupt value)")
      ->capture_default_str();
  import_cmd->add_option("--max-accel-mps2", f->o.plausible.max_accel_mps2,
                         "The same for either acc_val component")
      ->capture_default_str();
  import_cmd->add_option("--max-waypoint-step-m", f->o.plausible.max_step_m,
                         "The same for a step between waypoints 0.5 s apart (a pose that teleports)")
      ->capture_default_str();
  import_cmd->add_option("--on-bad-reason", f->on_bad_reason,
                         "A reasons field that is empty, not text or over 64 kB: error (the row is unusable, named "
                         "with its line) or skip (the row is kept without reasoning and counted)")
      ->capture_default_str()
      ->check(CLI::IsMember({"error", "skip"}));
}

void AddExport(cli::Tool& tool, release::ExportOptions* o) {
  CLI::App* export_cmd = tool.AddSubcommand(
      "export-navidrive", "A run's shards -> the released JSONL layout (command, reasons, action_future when given)",
      [o]() -> Status {
        NAVI_RETURN_IF_ERROR(CheckOutputsDistinct({{"--out", o->out_path}}, {{"--clips", o->clips_path},
                                                                        {"--commands", o->commands_path},
                                                                        {"--reasons", o->reasons_path},
                                                                        {"--actions", o->actions_path}}));
        return release::ExportNavidrive(*o);
      });
  export_cmd->add_option("--clips", o->clips_path, "Clips shard")->required();
  export_cmd->add_option("--commands", o->commands_path, "Commands shard (default: the endpoint rule)");
  export_cmd->add_option("--reasons", o->reasons_path, "Reasons shard");
  export_cmd->add_option("--actions", o->actions_path, "Actions shard (action_future)");
  export_cmd->add_option("--out", o->out_path, "JSONL file to write")->required();
}

// Scene lists for splits the DAG makes itself (e.g. a scene-level hold-out of the train split).
struct SceneListFlags {
  std::string split = "train";
  int every = 0, offset = 0;
  bool invert = false;
};

Status PrintSceneList(const SceneListFlags& f) {
  NAVI_ASSIGN_OR_RETURN(std::vector<std::string> names, nusc::SplitScenes(f.split));
  std::string out;
  for (size_t i = 0; i < names.size(); ++i) {
    const bool every = f.every <= 0 || static_cast<int>(i) % f.every == f.offset;
    const bool pick = f.invert ? !every : every;
    if (pick) out += (out.empty() ? "" : ",") + names[i];
  }
  std::printf("%s\n", out.c_str());
  return Status::Ok();
}

void AddScenes(cli::Tool& tool, SceneListFlags* f) {
  CLI::App* scenes_cmd = tool.AddSubcommand(
      "scenes", "Print an official split's scene names, comma-separated (optionally every N-th from an offset)",
      [f]() { return PrintSceneList(*f); });
  scenes_cmd->add_option("--split", f->split, "train, val, mini_train or mini_val")->capture_default_str();
  scenes_cmd->add_option("--every", f->every, "Keep every N-th scene (0: all)")->capture_default_str();
  scenes_cmd->add_option("--offset", f->offset, "... starting at this index")->capture_default_str();
  scenes_cmd->add_flag("--invert", f->invert, "Print the other scenes instead (the complement)");
}

}  // namespace

int main(int argc, char** argv) {
  ReexecWithMallocTunables(argv);
  cli::Tool tool("nusc-slice",
                 "Cut nuScenes scenes into clips (4 past + current + 12 future keyframes, stride 1) with waypoints "
                 "in the current ego frame, ego state, cameras and agents.\n"
                 "Examples:\n"
                 "  nusc-slice --dataroot /data/nuscenes --version v1.0-trainval --split train --out clips.arrow\n"
                 "  nusc-slice --dataroot /data/nuscenes --version v1.0-mini --scenes scene-0916 --out clips.arrow "
                 "--navidrive-jsonl clips.jsonl\n"
                 "  nusc-slice import-navidrive nuscenes_reasons_mini_Qwen_8B.jsonl --out imported/\n"
                 "(--version names the nuScenes table folder here; the tool's own version is --tool-version.)",
                 "--tool-version");
  SliceFlags slice;
  AddSliceFlags(&tool.app(), &slice);
  tool.SetMainBody([&] { return RunSlice(slice); });
  ImportFlags import_flags;
  AddImport(tool, &import_flags);
  release::ExportOptions export_options;
  AddExport(tool, &export_options);
  SceneListFlags scenes;
  AddScenes(tool, &scenes);
  return tool.Run(argc, argv);
}
