// driver-sft train: what every model kind shares — the options, the runtime, the examples — then
// the kind's own training (internal/driver_model.h).
#include <filesystem>

#include <fmt/format.h>

#include "driver/driver.h"
#include "driver/internal/driver_model.h"
#include "driver/internal/runtime.h"
#include "util/logging.h"

namespace navidrive::driver {

namespace {

Result<TrainingSet> LoadTrainingSet(const TrainOptions& o, const PromptOptions& prompt) {
  TrainingSet data;
  data.prompt = prompt;
  ASSIGN_OR_RETURN(data.train, AssembleExamples(o.train, prompt, true));
  if (!o.val.clips.empty()) {
    ShardPaths vp = o.val;
    if (vp.dataroot.empty()) vp.dataroot = o.train.dataroot;
    ASSIGN_OR_RETURN(data.val, AssembleExamples(vp, prompt, true));
  }
  std::filesystem::create_directories(o.out_dir);
  if (!o.export_jsonl.empty()) RETURN_IF_ERROR(WriteChatJsonl(data.train, o.export_jsonl));
  log::Info("{} training examples{}", data.train.size(),
            data.val.empty() ? "" : fmt::format(", {} validation", data.val.size()));
  return data;
}

}  // namespace

Result<TrainSummary> Train(const TrainOptions& o) {
  RETURN_IF_ERROR(o.Check());
  RETURN_IF_ERROR(PrepareRuntime(o.device, o.threads));
  const std::unique_ptr<DriverModel> model = MakeDriverModel(o.model.kind);
  ASSIGN_OR_RETURN(const TrainingSet data, LoadTrainingSet(o, model->TrainingPrompt(o)));
  return model->Train(o, data);
}

}  // namespace navidrive::driver
