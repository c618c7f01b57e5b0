// driver-sft predict: what every model kind shares — the options, the runtime, the saved model
// directories, the examples and the predictions shard — around the kind's own prediction.
#include <chrono>
#include <memory>

#include "driver/driver.h"
#include "driver/driver_model.h"
#include "driver/model/runtime.h"
#include "util/catch.h"
#include "util/logging.h"

namespace navidrive::driver {

namespace {

// Every stride-th example, with the prompt the model was trained on.
Result<std::vector<Example>> StridedExamples(const PredictOptions& o, const PromptOptions& prompt) {
  NAVI_ASSIGN_OR_RETURN(std::vector<Example> all, AssembleExamples(o.shards, prompt, false));
  std::vector<Example> ex;
  for (size_t i = 0; i < all.size(); i += static_cast<size_t>(o.stride)) ex.push_back(std::move(all[i]));
  return ex;
}

// --model and the ensemble's others, read; the others must be the first one's recipe with other
// weights: an LM with the same config.json but for "decode" (which the fingerprint leaves out).
Result<std::vector<ModelDir>> ReadModels(const PredictOptions& o) {
  std::vector<ModelDir> models;
  NAVI_ASSIGN_OR_RETURN(ModelDir first, ReadModelDir(o.model_dir));
  models.push_back(std::move(first));
  for (const std::string& dir : o.ensemble) {
    NAVI_ASSIGN_OR_RETURN(ModelDir m, ReadModelDir(dir));
    if (models[0].model.kind != ModelKind::kLm) {
      return Status::InvalidArgument("--model {}: an ensemble pools the samples of Driver LMs; {} is an ego-MLP",
                                     dir, o.model_dir);
    }
    if (Fingerprint(m.config_json) != Fingerprint(models[0].config_json)) {
      return Status::InvalidArgument("--model {}: its config.json is not {}'s (an ensemble's models share the "
                                     "architecture, tokenizer and prompt: one recipe trained with other --seed)",
                                     dir, o.model_dir);
    }
    models.push_back(std::move(m));
  }
  return models;
}

Result<PredictSummary> PredictChecked(const PredictOptions& o) {
  NAVI_RETURN_IF_ERROR(o.Check());
  // One torch / BLAS thread: predict's parallelism is its decoding lanes (--threads, lanes.h).
  NAVI_RETURN_IF_ERROR(PrepareRuntime(o.device, 1));
  NAVI_ASSIGN_OR_RETURN(const std::vector<ModelDir> models, ReadModels(o));
  PromptOptions prompt = models[0].prompt;
  if (o.no_reason && prompt.reason) {
    log::Info("--no-reason: the prompts leave out the reasoning {} was trained with", o.model_dir);
    prompt.reason = false;
  }
  NAVI_ASSIGN_OR_RETURN(const std::vector<Example> ex, StridedExamples(o, prompt));
  NAVI_ASSIGN_OR_RETURN(const std::unique_ptr<PredictionsWriter> out, PredictionsWriter::Open(o, models));
  PredictSummary sum;
  const auto t0 = std::chrono::steady_clock::now();
  NAVI_RETURN_IF_ERROR(MakeDriverModel(models[0].model.kind)->Predict(o, models, ex, out.get(), &sum));
  NAVI_RETURN_IF_ERROR(out->Finish());
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  sum.trajectories_per_s = sum.candidates / std::max(1e-9, sum.seconds);
  sum.tokens_per_s = sum.generated_tokens / std::max(1e-9, sum.seconds);
  log::Info("predicted {} clips, {} candidates in {:.1f} s ({:.1f} trajectories/s); {} parse failures; wrote {}",
            sum.rows, sum.candidates, sum.seconds, sum.trajectories_per_s, sum.parse_failures, o.out_path);
  return sum;
}

}  // namespace

Result<PredictSummary> Predict(const PredictOptions& o) {
  return CatchExceptions("driver-sft predict", [&] { return PredictChecked(o); });
}

}  // namespace navidrive::driver
