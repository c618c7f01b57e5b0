// driver-sft train: what every model kind shares — the options, the runtime, the ranks of a
// data-parallel run, the examples — then the kind's own training (driver_model.h).
#include <algorithm>
#include <filesystem>
#include <optional>

#include <fmt/format.h>

#include "driver/driver.h"
#include "driver/data/grammar.h"
#include "driver/train/collective.h"
#include "driver/driver_model.h"
#include "driver/model/model_dir.h"
#include "driver/model/runtime.h"
#include "util/catch.h"
#include "util/hash.h"
#include "util/logging.h"

namespace navidrive::driver {

namespace {

// --out as this run may take it: a directory holding another run is refused unless --overwrite
// (which removes that run: its checkpoints never mix with this one's) or --resume of the same
// run (the seed and the schedule and examples of checkpoints/run.json). Nothing is written
// before these checks, so a refusal leaves the directory as it was.
Status ClaimOutDir(const TrainOptions& o, const RunIdentity& id) {
  if (!HoldsRun(o.out_dir)) return Status::Ok();
  if (o.overwrite) {
    log::Info("--overwrite: removing the training run in {} (its checkpoints included)", o.out_dir);
    return RemoveRun(o.out_dir);
  }
  if (!o.resume && !HoldsWeights(o.out_dir)) {
    // Killed or failed before its first epoch: nothing of it to keep, and nothing to mix.
    log::Info("{}: removing the files of a run that left no weights (killed or failed before its first epoch)",
              o.out_dir);
    return RemoveRun(o.out_dir);
  }
  if (!o.resume) {
    return Status::InvalidArgument(
        "--out {} already holds a training run (config.json, checkpoints/, ...): give --overwrite to replace it, or "
        "--resume to continue it",
        o.out_dir);
  }
  NAVI_ASSIGN_OR_RETURN(const std::optional<RunIdentity> old, ReadRunIdentity(o.out_dir));
  if (!old) {
    log::Warn("--resume: {} has no {} (an earlier version's run): the seed of its checkpoints is not checked",
              o.out_dir, kRunIdentityFile);
    return Status::Ok();
  }
  if (old->seed != id.seed) {
    return Status::InvalidArgument(
        "--resume: the checkpoints in {} belong to a run with --seed {}, not --seed {}: continuing them would mix two "
        "runs (give --seed {}, or --overwrite to start over)",
        o.out_dir, old->seed, id.seed, old->seed);
  }
  if (old->schedule_hash != id.schedule_hash) {
    return Status::InvalidArgument(
        "--resume: the checkpoints in {} were trained on other examples or with other schedule options (--lr, "
        "--batch-size, --grad-accum, --warmup-frac, --min-lr-frac, --weight-decay, --clip, --init) than these "
        "(--overwrite starts over)",
        o.out_dir);
  }
  return Status::Ok();
}

// The training examples as one text, for the fingerprints below.
std::string ExamplesText(const TrainingSet& data) {
  std::string s;
  for (const std::vector<Example>* set : {&data.train, &data.val}) {
    for (const Example& e : *set) s += e.token + '\n' + e.system + e.reasoning + e.user + e.target + '\n';
    s += '|';
  }
  return s;
}

// What --resume must find unchanged besides the model (config.json's fingerprint): the seed, the
// schedule but for its length (--epochs and --max-steps may grow), the examples.
RunIdentity IdentityOf(const TrainOptions& o, const TrainingSet& data) {
  const std::string schedule = fmt::format("{} {} {} {} {} {} {} {}|", o.grad_accum, o.batch_size, o.lr, o.warmup_frac,
                                           o.min_lr_frac, o.weight_decay, o.clip_norm, o.init_dir);
  return {o.seed, HashBytes(schedule + ExamplesText(data))};
}

// Only rank 0 writes: the directory and the exported examples.
Result<TrainingSet> LoadTrainingSet(const TrainOptions& o, const PromptOptions& prompt, bool root) {
  TrainingSet data;
  data.prompt = prompt;
  NAVI_ASSIGN_OR_RETURN(data.train, AssembleExamples(o.train, prompt, true));
  if (o.reason_dropout > 0) {
    const int64_t with_text = std::count_if(data.train.begin(), data.train.end(),
                                            [](const Example& e) { return !e.reasoning.empty(); });
    const int64_t dropped = DropReasons(&data.train, o.reason_dropout, o.seed);
    log::Info("--reason-dropout {}: {} of the {} training examples with reasoning left without it ({} in all)",
              o.reason_dropout, dropped, with_text, data.train.size());
  }
  if (!o.val.clips.empty()) {
    ShardPaths vp = o.val;
    if (vp.dataroot.empty()) vp.dataroot = o.train.dataroot;
    NAVI_ASSIGN_OR_RETURN(data.val, AssembleExamples(vp, prompt, true));
  }
  if (root) {
    const RunIdentity id = IdentityOf(o, data);
    NAVI_RETURN_IF_ERROR(ClaimOutDir(o, id));
    NAVI_RETURN_IF_ERROR(CreateMarkedModelDir(o.out_dir));
    NAVI_RETURN_IF_ERROR(WriteRunIdentity(o.out_dir, id));
  }
  if (root && !o.export_jsonl.empty()) NAVI_RETURN_IF_ERROR(WriteChatJsonl(data.train, o.export_jsonl));
  log::Info("{} training examples{}", data.train.size(),
            data.val.empty() ? "" : fmt::format(", {} validation", data.val.size()));
  return data;
}

// The LM decodes under the step bound: say so when the clips' own truth often takes longer steps.
void WarnOfTruthOverBound(const TrainOptions& o, const TrainingSet& data) {
  if (o.model.kind != ModelKind::kLm) return;
  const std::string warning = TruthStepsWarning(CountTruthSteps(data.train, o.model.max_step_m), o.model.max_step_m);
  if (!warning.empty()) log::Warn("{}", warning);
}

// Shards the ego-MLP does not read (a pipeline passes the same ones to every model kind): said,
// so that nobody takes them for used.
void WarnOfUnreadShards(const TrainOptions& o) {
  if (o.model.kind != ModelKind::kMlp) return;
  for (const auto& [flag, path] : {std::pair{"--reasons", &o.train.reasons}, {"--actions", &o.train.actions},
                                   {"--val-reasons", &o.val.reasons}, {"--val-actions", &o.val.actions}}) {
    if (!path->empty()) log::Warn("{} {}: not read: --model mlp reads only the ego state and the command", flag, *path);
  }
}

// What every rank must share to train one model: the model and prompt options, the schedule,
// and the examples themselves (each rank reads the shards on its own).
std::string TrainingFingerprint(const TrainOptions& o, const TrainingSet& data) {
  std::string s = ConfigJson(o.model, data.prompt, "");
  s += fmt::format("|{} {} {} {} {} {} {} {} {} {} {} {}|", o.epochs, o.grad_accum, o.batch_size, o.lr, o.warmup_frac,
                   o.min_lr_frac, o.weight_decay, o.clip_norm, o.seed, o.max_steps, o.resume, o.init_dir);
  return HashBytes(s + ExamplesText(data));
}

Result<TrainSummary> TrainRank(const TrainOptions& o, Collective& ranks) {
  if (ranks.enabled()) {
    log::Info("rank {} of {} ({}), rendezvous at {}:{}", ranks.rank(), ranks.world_size(), o.dist.launcher,
              o.dist.master_addr, o.dist.master_port);
  }
  const std::unique_ptr<DriverModel> model = MakeDriverModel(o.model.kind);
  const bool was_complete = o.resume && IsCompleteModelDir(o.out_dir);
  NAVI_ASSIGN_OR_RETURN(const TrainingSet data, LoadTrainingSet(o, model->TrainingPrompt(o), ranks.root()));
  if (ranks.root()) {
    WarnOfTruthOverBound(o, data);
    WarnOfUnreadShards(o);
  }
  NAVI_RETURN_IF_ERROR(ranks.Agree("training options and examples", TrainingFingerprint(o, data)));
  Result<TrainSummary> summary = model->Train(o, data, ranks);
  if (!summary.ok()) {
    // A resume refused before it trained (other model options, a tokenizer that does not match)
    // leaves a finished model as it was: without the marker LoadTrainingSet gave it.
    const StatusCode code = summary.status().code();
    if (ranks.root() && was_complete && (code == StatusCode::kInvalidArgument || code == StatusCode::kInvalidData)) {
      (void)MarkComplete(o.out_dir);
    }
    return summary.status();
  }
  if (ranks.root()) NAVI_RETURN_IF_ERROR(MarkComplete(o.out_dir));
  return summary;
}

Result<TrainSummary> TrainChecked(const TrainOptions& o) {
  NAVI_RETURN_IF_ERROR(o.Check());
  NAVI_RETURN_IF_ERROR(PrepareRuntime(o.device, TrainThreads(o.threads)));
  Result<std::unique_ptr<Collective>> connected = Collective::Connect(o.dist, o.device);
  if (!connected.ok()) return connected.status().WithContext(fmt::format("rank {}", o.dist.rank));
  const std::unique_ptr<Collective> ranks = std::move(connected).value();
  if (!ranks->enabled()) return TrainRank(o, *ranks);
  // rank 0 speaks for the run; the others only warn (no progress bars, no repeated lines)
  const log::Level level = log::GetLevel();
  if (!ranks->root() && level < log::Level::kWarning) log::SetLevel(log::Level::kWarning);
  Result<TrainSummary> summary = TrainRank(o, *ranks);
  log::SetLevel(level);
  if (!summary.ok()) return summary.status().WithContext(fmt::format("rank {}", ranks->rank()));
  return summary;
}

}  // namespace

Result<TrainSummary> Train(const TrainOptions& o) {
  return CatchExceptions("driver-sft train", [&] { return TrainChecked(o); });
}

}  // namespace navidrive::driver
