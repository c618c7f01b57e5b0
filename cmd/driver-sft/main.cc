// driver-sft: train the Driver from the shards, sample K trajectories from it, export the
// examples as chat JSONL, split a run's shards by scene, score predictions.
#include <cstdio>
#include <filesystem>
#include <utility>
#include <vector>

#include "driver/driver.h"
#include "driver/data/score.h"
#include "driver/data/tokenizer.h"
#include "clip/scene_split.h"
#include "util/cli.h"
#include "util/file.h"
#include "util/logging.h"

using namespace navidrive;

namespace {

void AddPromptFlags(CLI::App* app, driver::PromptOptions* p, std::string* target) {
  app->add_flag("--reason,!--no-reason", p->reason, "Navigator reasoning in the prompt")->capture_default_str();
  app->add_flag("--command,!--no-command", p->command, "High-level command in the prompt")->capture_default_str();
  app->add_flag("--image,!--no-image", p->image, "Front-camera image (CNN visual tokens)")->capture_default_str();
  app->add_option("--target", *target, "waypoints or actions")->capture_default_str()
      ->check(CLI::IsMember({"waypoints", "actions"}));
}

void AddShardFlags(CLI::App* app, driver::ShardPaths* s, bool actions) {
  app->add_option("--clips", s->clips, "Clips shard");
  app->add_option("--commands", s->commands, "Commands shard (row-aligned)");
  app->add_option("--reasons", s->reasons, "Reasons shard (row-aligned)");
  if (actions) app->add_option("--actions", s->actions, "Actions shard (row-aligned), for --target actions");
  app->add_option("--dataroot", s->dataroot, "Directory the clips' image_paths are relative to");
}

// The shards of `s` as inputs an output must not be, their flags with `prefix` ("--val-").
void AddInputs(const driver::ShardPaths& s, const std::string& prefix, std::vector<FlagPath>* inputs) {
  for (const auto& [flag, path] : {std::pair{"clips", &s.clips}, {"commands", &s.commands}, {"reasons", &s.reasons},
                                   {"actions", &s.actions}}) {
    inputs->push_back({prefix + flag, *path});
  }
}

Status CheckTrainPaths(const driver::TrainOptions& o) {
  std::vector<FlagPath> inputs = {{"--init", o.init_dir}};
  AddInputs(o.train, "--", &inputs);
  AddInputs(o.val, "--val-", &inputs);
  return CheckOutputsDistinct({{"--out", o.out_dir, true}, {"--export-jsonl", o.export_jsonl}}, inputs);
}

// split writes OUT/train_<name> and OUT/val_<name> for each shard.
Status CheckSplitPaths(const clip::SceneSplitOptions& o) {
  std::vector<FlagPath> inputs, outputs;
  for (const std::string& shard : o.shards) {
    inputs.push_back({"shard", shard});
    const std::filesystem::path name = std::filesystem::path(shard).filename();
    for (const char* part : {"train_", "val_"}) {
      outputs.push_back({"--out-dir", (std::filesystem::path(o.out_dir) / (part + name.string())).string()});
    }
  }
  return CheckOutputsDistinct(outputs, inputs);
}

}  // namespace

int main(int argc, char** argv) {
  cli::Tool tool("driver-sft",
                 "Train the NaviDriveVLM Driver (decoder-only transformer, or --model mlp) and sample trajectories.\n"
                 "Examples:\n"
                 "  driver-sft train --clips C --commands K --reasons R --preset small --out model/\n"
                 "  driver-sft predict --model model/ --clips C --commands K --reasons R --k 6 --out predictions.arrow");

  // train
  driver::TrainOptions train;
  std::string train_target = "waypoints", preset = "small", model_kind = "lm", numbers = "pieces", train_device = "cpu";
  int vocab = 0, layers = 0, width = 0, heads = 0, context = 0, ego_tokens = -1, dist_timeout_s = 60;
  double train_max_step_m = driver::kDefaultMaxStepM;
  CLI::App* t = tool.AddSubcommand("train", "Train a Driver model into --out", [&]() -> Status {
    NAVI_ASSIGN_OR_RETURN(const driver::Preset preset_choice, driver::ParsePreset(preset));
    train.model = driver::PresetConfig(preset_choice);
    NAVI_ASSIGN_OR_RETURN(train.model.kind, driver::ParseModelKind(model_kind));
    if (vocab > 0) train.model.vocab_size = vocab;
    NAVI_ASSIGN_OR_RETURN(train.model.numbers, driver::ParseNumberTokens(numbers));
    if (layers > 0) train.model.n_layers = layers;
    if (width > 0) train.model.d_model = width, train.model.d_ff = 4 * width;
    if (heads > 0) train.model.n_heads = heads;
    if (context > 0) train.model.context = context;
    if (ego_tokens >= 0) train.model.ego_tokens = ego_tokens;
    train.model.image = train.prompt.image;
    train.model.max_step_m = train_max_step_m;
    NAVI_ASSIGN_OR_RETURN(train.prompt.target, driver::ParseTarget(train_target));
    NAVI_ASSIGN_OR_RETURN(train.device, driver::ParseDevice(train_device));
    NAVI_ASSIGN_OR_RETURN(train.dist, driver::DistributedFromEnvironment());
    train.dist.timeout_s = dist_timeout_s;
    NAVI_RETURN_IF_ERROR(train.Check());
    NAVI_RETURN_IF_ERROR(CheckTrainPaths(train));
    NAVI_ASSIGN_OR_RETURN(driver::TrainSummary s, driver::Train(train));
    if (train.dist.rank != 0) return Status::Ok();
    if (train.dist.enabled()) {
      std::printf("{\"world_size\": %d, \"allreduce_seconds\": %.3f}\n", train.dist.world_size, s.gradient_sum_seconds);
    }
    std::printf("{\"steps\": %lld, \"tokens\": %lld, \"seconds\": %.2f, \"tokens_per_s\": %.1f, \"parameters\": %lld, "
                "\"final_loss\": %.6f, \"val_loss\": %.6f, \"truncated_prompts\": %lld}\n",
                static_cast<long long>(s.steps), static_cast<long long>(s.tokens), s.seconds, s.tokens_per_s,
                static_cast<long long>(s.parameters), s.step_losses.empty() ? 0.0 : s.step_losses.back(),
                s.val_losses.empty() ? -1.0 : s.val_losses.back(), static_cast<long long>(s.truncated_prompts));
    return Status::Ok();
  });
  AddShardFlags(t, &train.train, true);
  AddPromptFlags(t, &train.prompt, &train_target);
  t->add_option("--val-clips", train.val.clips, "Validation clips shard (validation loss per epoch)");
  t->add_option("--val-commands", train.val.commands, "Validation commands shard");
  t->add_option("--val-reasons", train.val.reasons, "Validation reasons shard");
  t->add_option("--val-actions", train.val.actions, "Validation actions shard");
  t->add_option("--preset", preset, "tiny or small")->capture_default_str()->check(CLI::IsMember({"tiny", "small"}));
  t->add_option("--model", model_kind, "lm (transformer) or mlp (ego-MLP baseline)")->capture_default_str()
      ->check(CLI::IsMember({"lm", "mlp"}));
  t->add_option("--layers", layers, "Override the preset's layer count");
  t->add_option("--width", width, "Override the preset's model width (d_ff = 4 x width)");
  t->add_option("--heads", heads, "Override the preset's head count");
  t->add_option("--context", context, "Override the preset's context length");
  t->add_option("--vocab-size", vocab, "Override the preset's tokenizer size");
  t->add_option("--number-tokens", numbers,
                "How the tokenizer spells numbers: pieces (12.34 -> 12 .34: whole meters, then centimeters) or "
                "digits (1 2 . 3 4)")
      ->capture_default_str()
      ->check(CLI::IsMember({"pieces", "digits"}));
  t->add_option("--ego-tokens", ego_tokens,
                "Override the preset's ego-status encoder: numeric ego inputs -> N prefix embeddings (0: text only)");
  t->add_option("--out", train.out_dir,
                "Model directory: config.json, tokenizer.json, model.pt, checkpoints/epoch-N.pt, metrics.csv and a "
                "TensorBoard event file of the same rows (tensorboard --logdir DIR)");
  t->add_option("--epochs", train.epochs, "Epochs")->capture_default_str();
  t->add_option("--grad-accum", train.grad_accum, "Micro-batches per optimizer step")->capture_default_str();
  t->add_option("--batch-size", train.batch_size, "Sequences per micro-batch")->capture_default_str();
  t->add_option("--lr", train.lr, "Peak learning rate (AdamW)")->capture_default_str();
  t->add_option("--warmup-frac", train.warmup_frac, "Linear warmup, fraction of the steps")->capture_default_str();
  t->add_option("--min-lr-frac", train.min_lr_frac, "Cosine floor, fraction of --lr")->capture_default_str();
  t->add_option("--weight-decay", train.weight_decay, "AdamW weight decay")->capture_default_str();
  t->add_option("--clip", train.clip_norm, "Gradient norm clip")->capture_default_str();
  t->add_option("--seed", train.seed, "Seed of initialization and data order")->capture_default_str();
  t->add_flag("--resume", train.resume, "Continue from the last checkpoint in --out");
  t->add_option("--init", train.init_dir,
                "Fine-tune a trained Driver LM directory: its architecture, tokenizer and weights (model flags "
                "ignored), fresh optimizer and schedule");
  t->add_option("--threads", train.threads, "Torch intra-op threads (0: default)");
  t->add_option("--device", train_device, "cpu or cuda")->capture_default_str();
  t->add_option("--max-steps", train.max_steps, "Stop after this many optimizer steps");
  t->add_option("--export-jsonl", train.export_jsonl, "Also write the training examples as chat JSONL");
  t->add_option("--max-step-m", train_max_step_m,
                "Step bound saved in config.json for predict (--model lm): no decoded waypoint more than this many "
                "meters from the one before (the first from the ego origin); with --target actions, no step whose "
                "speeds (the clip's, integrated) allow more. Warns when the training clips' own truth exceeds it on "
                "more than 1 % of them")
      ->capture_default_str();
  t->add_option("--dist-timeout", dist_timeout_s,
                "Data-parallel runs (torchrun's RANK / WORLD_SIZE / MASTER_ADDR / MASTER_PORT, or srun's "
                "SLURM_PROCID / SLURM_NTASKS): seconds a rank waits for the others before it fails")
      ->capture_default_str();

  // predict
  driver::PredictOptions pred;
  std::string select_name = "risk", pred_device = "cpu", decoder_name = "shared-prefix";
  double pred_max_step_m = 0;
  CLI::Option* pred_max_step = nullptr;
  std::vector<std::string> pred_models;
  CLI::App* p = tool.AddSubcommand("predict", "Sample K trajectories per clip into a predictions shard", [&]() -> Status {
    if (!pred_models.empty()) {
      pred.model_dir = pred_models.front();
      pred.ensemble.assign(pred_models.begin() + 1, pred_models.end());
    }
    NAVI_ASSIGN_OR_RETURN(pred.select, driver::ParseSelection(select_name));
    NAVI_ASSIGN_OR_RETURN(pred.device, driver::ParseDevice(pred_device));
    NAVI_ASSIGN_OR_RETURN(pred.decoder, driver::ParseDecoder(decoder_name));
    if (pred_max_step->count() > 0) pred.max_step_m = pred_max_step_m;
    NAVI_RETURN_IF_ERROR(pred.Check());
    std::vector<FlagPath> pred_inputs;
    for (const std::string& m : pred_models) pred_inputs.push_back({"--model", m});
    AddInputs(pred.shards, "--", &pred_inputs);
    NAVI_RETURN_IF_ERROR(CheckOutputsDistinct({{"--out", pred.out_path}}, pred_inputs));
    NAVI_ASSIGN_OR_RETURN(driver::PredictSummary s, driver::Predict(pred));
    std::printf("{\"rows\": %lld, \"candidates\": %lld, \"parse_failures\": %lld, \"seconds\": %.2f, "
                "\"trajectories_per_s\": %.2f, \"generated_tokens_per_s\": %.1f, \"truncated_prompts\": %lld, "
                "\"max_step_m\": %g, \"decoded_rows\": %lld, \"bound_hit_rows\": %lld, \"bound_redraws\": %lld}\n",
                static_cast<long long>(s.rows), static_cast<long long>(s.candidates),
                static_cast<long long>(s.parse_failures), s.seconds, s.trajectories_per_s, s.tokens_per_s,
                static_cast<long long>(s.truncated_prompts), s.max_step_m, static_cast<long long>(s.decoded_rows),
                static_cast<long long>(s.bound_hit_rows), static_cast<long long>(s.bound_redraws));
    return Status::Ok();
  });
  p->add_option("--model", pred_models,
                "Model directory. Given more than once (with --samples): an ensemble of the same recipe trained with "
                "other --seed, whose models each decode their share of a clip's samples; the candidates are chosen "
                "from them all and scored under the mixture (log of the models' mean probability)");
  AddShardFlags(p, &pred.shards, false);
  p->add_option("--out", pred.out_path, "Predictions shard to write");
  p->add_option("--k", pred.k, "Candidates per clip")->capture_default_str();
  p->add_flag("--greedy-first,!--no-greedy-first", pred.greedy_first, "Candidate 0 is the greedy decode")->capture_default_str();
  p->add_option("--samples", pred.samples,
                "Decode M >= K samples per clip and write K candidates chosen from them: candidate 0 their "
                "coordinate-wise median, 1..K-1 by --select (replaces --greedy-first; 0: off)")
      ->capture_default_str();
  p->add_option("--select", select_name,
                "With --samples: risk = the K-1 candidates (from the cluster means and the samples) that lower the "
                "mean at-time L2 at 1/2/3 s the samples expect when each, as the truth, picks its nearest by ADE "
                "(4-6 s are not charged and come out worse), then (waypoint targets) each one's first 3 s the "
                "geometric median of the samples that pick it; clusters = the means of the other clusters of a "
                "k-means that holds the median as one center")
      ->capture_default_str();
  p->add_option("--temperature", pred.temperature, "Sampling temperature")->capture_default_str();
  p->add_option("--top-p", pred.top_p, "Nucleus mass")->capture_default_str();
  p->add_flag("--constrained,!--unconstrained", pred.constrained, "Grammar-constrained decoding")->capture_default_str();
  pred_max_step = p->add_option(
      "--max-step-m", pred_max_step_m,
      "Step bound of the constrained decode: a drawn token that would take a waypoint more than this many meters "
      "from the one before (the first from the ego origin; --target actions: a step its speeds allow) is drawn "
      "again among those that do not, and the greedy row takes the best of those. Default: the model's "
      "(config.json decode.max_step_m; none for a model trained before the bound, with a warning). Hits are "
      "counted on stderr, in the JSON line and per clip in the shard's bound_hits column");
  p->add_option("--batch-size", pred.batch_size,
                "Clips per decoding batch (0: about 48 decoded rows on the CPU, e.g. 8 clips at --k 6 and one at "
                "--samples 96, so that a batch's keys / values stay in cache; about 768 on a GPU). Any size draws the "
                "same way; the padding of a batch's prompts moves the logits in their last bits, which once in a "
                "while changes a draw")
      ->capture_default_str();
  p->add_option("--stride", pred.stride, "Predict every n-th clip")->capture_default_str();
  p->add_option("--seed", pred.seed, "Sampling seed")->capture_default_str();
  p->add_option("--threads", pred.threads,
                "Decoding threads: that many --batch-size batches of clips decode at once, one core each; the "
                "candidates are the same whatever the count (0: one per core)")
      ->capture_default_str();
  p->add_option("--device", pred_device, "cpu or cuda")->capture_default_str();
  p->add_option("--decoder", decoder_name,
                "shared-prefix: a prompt's keys / values attended to once for all its rows; reference: repeated "
                "for every row, the model's own forward pass (the first implementation's way, several times slower; "
                "also what --device cuda runs)")
      ->capture_default_str();

  // export
  driver::ShardPaths ex_paths;
  driver::PromptOptions ex_prompt;
  std::string ex_target = "waypoints", ex_out;
  CLI::App* e = tool.AddSubcommand("export", "Write the examples as chat-format JSONL (system / user / assistant)", [&]() -> Status {
    NAVI_ASSIGN_OR_RETURN(ex_prompt.target, driver::ParseTarget(ex_target));
    if (ex_out.empty()) return Status::InvalidArgument("--out is required");
    std::vector<FlagPath> ex_inputs;
    AddInputs(ex_paths, "--", &ex_inputs);
    NAVI_RETURN_IF_ERROR(CheckOutputsDistinct({{"--out", ex_out}}, ex_inputs));
    NAVI_ASSIGN_OR_RETURN(auto examples, driver::AssembleExamples(ex_paths, ex_prompt, true));
    NAVI_RETURN_IF_ERROR(driver::WriteChatJsonl(examples, ex_out));
    log::Info("wrote {} examples to {}", examples.size(), ex_out);
    return Status::Ok();
  });
  AddShardFlags(e, &ex_paths, true);
  AddPromptFlags(e, &ex_prompt, &ex_target);
  e->add_option("--out", ex_out, "JSONL file to write");

  // split
  clip::SceneSplitOptions split;
  CLI::App* sp = tool.AddSubcommand("split", "Split row-aligned shards by scene into OUT/train_* and OUT/val_*",
                                    [&]() -> Status {
                                      NAVI_RETURN_IF_ERROR(CheckSplitPaths(split));
                                      return clip::SplitByScene(split);
                                    });
  sp->add_option("shards", split.shards, "Shards, the clips shard first")->required();
  sp->add_option("--out-dir", split.out_dir, "Output directory")->required();
  sp->add_option("--val-scenes", split.num_val_scenes, "Scenes held out")->capture_default_str();
  sp->add_option("--seed", split.seed, "Shuffle seed")->capture_default_str();

  // score
  driver::ScoreOptions score;
  CLI::App* sc = tool.AddSubcommand("score", "L2 of a predictions shard (single and min-of-K, both conventions) and CV", [&]() -> Status {
    NAVI_RETURN_IF_ERROR(CheckOutputsDistinct({{"--out", score.out_path}},
                                         {{"--clips", score.clips_path}, {"--predictions", score.predictions_path}}));
    NAVI_ASSIGN_OR_RETURN(const std::string text, driver::ScorePredictions(score));
    std::fputs(text.c_str(), stdout);
    return Status::Ok();
  });
  sc->add_option("--clips", score.clips_path, "Clips shard (ground truth)");
  sc->add_option("--predictions", score.predictions_path, "Predictions shard");
  sc->add_option("--out", score.out_path, "JSON file to write");
  return tool.Run(argc, argv);
}
