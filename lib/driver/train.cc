// driver-sft train: what every model kind shares — the options, the runtime, the ranks of a
// data-parallel run, the examples — then the kind's own training (driver_model.h).
#include <filesystem>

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

// Only rank 0 writes: the directory and the exported examples.
Result<TrainingSet> LoadTrainingSet(const TrainOptions& o, const PromptOptions& prompt, bool root) {
  TrainingSet data;
  data.prompt = prompt;
  NAVI_ASSIGN_OR_RETURN(data.train, AssembleExamples(o.train, prompt, true));
  if (!o.val.clips.empty()) {
    ShardPaths vp = o.val;
    if (vp.dataroot.empty()) vp.dataroot = o.train.dataroot;
    NAVI_ASSIGN_OR_RETURN(data.val, AssembleExamples(vp, prompt, true));
  }
  if (root) {
    NAVI_RETURN_IF_ERROR(CreateMarkedModelDir(o.out_dir));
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

// What every rank must share to train one model: the model and prompt options, the schedule,
// and the examples themselves (each rank reads the shards on its own).
std::string TrainingFingerprint(const TrainOptions& o, const TrainingSet& data) {
  std::string s = ConfigJson(o.model, data.prompt, "");
  s += fmt::format("|{} {} {} {} {} {} {} {} {} {} {} {}|", o.epochs, o.grad_accum, o.batch_size, o.lr, o.warmup_frac,
                   o.min_lr_frac, o.weight_decay, o.clip_norm, o.seed, o.max_steps, o.resume, o.init_dir);
  for (const std::vector<Example>* set : {&data.train, &data.val}) {
    for (const Example& e : *set) s += e.token + '\n' + e.system + e.reasoning + e.user + e.target + '\n';
    s += '|';
  }
  return HashBytes(s);
}

Result<TrainSummary> TrainRank(const TrainOptions& o, Collective& ranks) {
  if (ranks.enabled()) {
    log::Info("rank {} of {} ({}), rendezvous at {}:{}", ranks.rank(), ranks.world_size(), o.dist.launcher,
              o.dist.master_addr, o.dist.master_port);
  }
  const std::unique_ptr<DriverModel> model = MakeDriverModel(o.model.kind);
  NAVI_ASSIGN_OR_RETURN(const TrainingSet data, LoadTrainingSet(o, model->TrainingPrompt(o), ranks.root()));
  if (ranks.root()) WarnOfTruthOverBound(o, data);
  NAVI_RETURN_IF_ERROR(ranks.Agree("training options and examples", TrainingFingerprint(o, data)));
  NAVI_ASSIGN_OR_RETURN(TrainSummary summary, model->Train(o, data, ranks));
  if (ranks.root()) NAVI_RETURN_IF_ERROR(MarkComplete(o.out_dir));
  return summary;
}

Result<TrainSummary> TrainChecked(const TrainOptions& o) {
  NAVI_RETURN_IF_ERROR(o.Check());
  NAVI_RETURN_IF_ERROR(PrepareRuntime(o.device, o.threads));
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
