// driver-sft: train the Driver from the shards, sample K trajectories from it, export the
// examples as chat JSONL, split a run's shards by scene, score predictions.
#include <cstdio>
#include <filesystem>
#include <utility>
#include <vector>

#include "driver/driver.h"
#include "driver/data/score.h"
#include "driver/summary_json.h"
#include "driver/data/tokenizer.h"
#include "clip/scene_split.h"
#include "util/cli.h"
#include "util/file.h"
#include "util/json.h"
#include "util/logging.h"

using namespace navidrive;

namespace {

void AddPromptFlags(CLI::App* app, driver::PromptOptions* p, std::string* target, std::string* reason_from) {
  app->add_flag("--reason,!--no-reason", p->reason, "Navigator reasoning in the prompt")->capture_default_str();
  app->add_option("--reason-from", *reason_from,
                  "Whose reasoning a prompt carries: own, or other-scene (the ablation's control: every clip gets the "
                  "text of a clip of another scene, the same texts with their information about the clip gone; "
                  "saved in config.json, so predict does the same)")
      ->capture_default_str()
      ->check(CLI::IsMember({"own", "other-scene"}));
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
  if (!o.val_scenes_of.empty()) inputs.push_back({"--val-scenes-of", o.val_scenes_of});
  return CheckOutputsDistinct(outputs, inputs);
}

// train: the flags as given; TrainOptionsFrom applies the preset and then the overrides.
struct TrainFlags {
  driver::TrainOptions o;
  std::string target = "waypoints", preset = "small", kind = "lm", numbers = "pieces", device = "cpu", step = "fast",
              reason_from = "own", precision = "auto";
  int vocab = 0, layers = 0, width = 0, heads = 0, context = 0, ego_tokens = -1, dist_timeout_s = 60;
  double max_step_m = driver::kDefaultMaxStepM;
  CLI::Option* reason_flag = nullptr;  // --reason / --no-reason, to tell a given --reason from the default
};

Result<driver::TrainOptions> TrainOptionsFrom(const TrainFlags& f) {
  driver::TrainOptions o = f.o;
  NAVI_ASSIGN_OR_RETURN(const driver::Preset preset, driver::ParsePreset(f.preset));
  o.model = driver::PresetConfig(preset);
  NAVI_ASSIGN_OR_RETURN(o.model.kind, driver::ParseModelKind(f.kind));
  if (f.vocab > 0) o.model.vocab_size = f.vocab;
  NAVI_ASSIGN_OR_RETURN(o.model.numbers, driver::ParseNumberTokens(f.numbers));
  if (f.layers > 0) o.model.n_layers = f.layers;
  if (f.width > 0) o.model.d_model = f.width, o.model.d_ff = 4 * f.width;
  if (f.heads > 0) o.model.n_heads = f.heads;
  if (f.context > 0) o.model.context = f.context, o.context_given = true;
  if (f.ego_tokens >= 0) o.model.ego_tokens = f.ego_tokens;
  o.model.image = o.prompt.image;
  o.model.max_step_m = f.max_step_m;
  NAVI_ASSIGN_OR_RETURN(o.prompt.target, driver::ParseTarget(f.target));
  NAVI_ASSIGN_OR_RETURN(o.prompt.reason_from, driver::ParseReasonFrom(f.reason_from));
  NAVI_ASSIGN_OR_RETURN(o.device, driver::ParseDevice(f.device));
  NAVI_ASSIGN_OR_RETURN(o.step, driver::ParseTrainStep(f.step));
  NAVI_ASSIGN_OR_RETURN(o.precision, driver::ParseTrainPrecision(f.precision));
  NAVI_ASSIGN_OR_RETURN(o.dist, driver::DistributedFromEnvironment());
  o.dist.timeout_s = f.dist_timeout_s;
  if (o.model.kind == driver::ModelKind::kMlp && f.reason_flag->count() > 0 && o.prompt.reason) {
    return Status::InvalidArgument("--reason puts reasoning into the LM's prompt; --model mlp reads only the ego "
                                   "state and the command (drop --reason, or train --model lm)");
  }
  NAVI_RETURN_IF_ERROR(o.Check());
  return o;
}

Status RunTrain(const TrainFlags& f) {
  NAVI_ASSIGN_OR_RETURN(const driver::TrainOptions o, TrainOptionsFrom(f));
  NAVI_RETURN_IF_ERROR(CheckTrainPaths(o));
  NAVI_ASSIGN_OR_RETURN(const driver::TrainSummary s, driver::Train(o));
  if (o.dist.rank != 0) return Status::Ok();
  if (o.dist.enabled()) std::printf("%s\n", DumpSpaced(driver::DistributedSummaryJson(o.dist, s)).c_str());
  std::printf("%s\n", DumpSpaced(driver::TrainSummaryJson(s)).c_str());
  return Status::Ok();
}

void AddTrainFlags(CLI::App* t, TrainFlags* f) {
  AddShardFlags(t, &f->o.train, true);
  AddPromptFlags(t, &f->o.prompt, &f->target, &f->reason_from);
  f->reason_flag = t->get_option("--reason");
  t->add_option("--val-clips", f->o.val.clips, "Validation clips shard (validation loss per epoch)");
  t->add_option("--val-commands", f->o.val.commands, "Validation commands shard");
  t->add_option("--val-reasons", f->o.val.reasons, "Validation reasons shard");
  t->add_option("--val-actions", f->o.val.actions, "Validation actions shard");
  t->add_option("--preset", f->preset, "tiny or small")->capture_default_str()->check(CLI::IsMember({"tiny", "small"}));
  t->add_option("--model", f->kind, "lm (transformer) or mlp (ego-MLP baseline)")->capture_default_str()
      ->check(CLI::IsMember({"lm", "mlp"}));
  t->add_option("--layers", f->layers, "Override the preset's layer count")->check(CLI::Range(1, 1 << 20));
  t->add_option("--width", f->width, "Override the preset's model width (d_ff = 4 x width)")->check(CLI::Range(1, 1 << 20));
  t->add_option("--heads", f->heads, "Override the preset's head count")->check(CLI::Range(1, 1 << 20));
  t->add_option("--context", f->context, "Override the preset's context length")->check(CLI::Range(1, 1 << 20));
  t->add_option("--vocab-size", f->vocab, "Override the preset's tokenizer size")->check(CLI::Range(1, 1 << 20));
  t->add_option("--number-tokens", f->numbers,
                "How the tokenizer spells numbers: pieces (12.34 -> 12 .34: whole meters, then centimeters) or "
                "digits (1 2 . 3 4)")
      ->capture_default_str()
      ->check(CLI::IsMember({"pieces", "digits"}));
  t->add_option("--ego-tokens", f->ego_tokens,
                "Override the preset's ego-status encoder: numeric ego inputs -> N prefix embeddings (0: text only)")
      ->check(CLI::Range(0, 1 << 10));
  t->add_option("--out", f->o.out_dir,
                "Model directory: config.json, tokenizer.json, model.pt, checkpoints/epoch-N.pt, metrics.csv and a "
                "TensorBoard event file of the same rows (tensorboard --logdir DIR)");
  t->add_option("--epochs", f->o.epochs, "Epochs")->capture_default_str();
  t->add_option("--grad-accum", f->o.grad_accum, "Micro-batches per optimizer step")->capture_default_str();
  t->add_option("--batch-size", f->o.batch_size, "Sequences per micro-batch")->capture_default_str();
  t->add_option("--lr", f->o.lr, "Peak learning rate (AdamW)")->capture_default_str();
  t->add_option("--warmup-frac", f->o.warmup_frac, "Linear warmup, fraction of the steps")->capture_default_str();
  t->add_option("--min-lr-frac", f->o.min_lr_frac, "Cosine floor, fraction of --lr")->capture_default_str();
  t->add_option("--weight-decay", f->o.weight_decay, "AdamW weight decay")->capture_default_str();
  t->add_option("--clip", f->o.clip_norm, "Gradient norm clip")->capture_default_str();
  t->add_option("--seed", f->o.seed, "Seed of initialization and data order")->capture_default_str();
  t->add_flag("--resume", f->o.resume, "Continue from the last checkpoint in --out (the same run: seed, schedule)");
  t->add_flag("--overwrite", f->o.overwrite,
              "--out may hold another training run: remove it first (without this, such a directory is refused)");
  t->add_option("--init", f->o.init_dir,
                "Fine-tune a trained Driver LM directory: its architecture, tokenizer and weights (model flags "
                "ignored), fresh optimizer and schedule");
  t->add_option("--threads", f->o.threads, "Torch intra-op threads (0: default)");
  t->add_option("--device", f->device, "cpu or cuda")->capture_default_str();
  t->add_option("--step", f->step,
                "How the LM's forward and backward run on the CPU: fast (the linear layers and the causal attention "
                "over each sequence's real tokens by oneDNN products, written out) or reference (torch's autograd "
                "over the same modules; the same losses up to float rounding, slower)")
      ->capture_default_str()
      ->check(CLI::IsMember({"fast", "reference"}));
  t->add_option("--precision", f->precision,
                "The fast step's linear-layer products: bf16 (bfloat16 operands, float accumulation; the weights, "
                "gradients and optimizer stay float), fp32, or auto (bf16 where the CPU multiplies bfloat16 natively, "
                "AVX-512 BF16; fp32 elsewhere). The summary's \"precision\" says which ran")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "fp32", "bf16"}));
  t->add_option("--max-steps", f->o.max_steps, "Stop after this many optimizer steps");
  t->add_option("--export-jsonl", f->o.export_jsonl, "Also write the training examples as chat JSONL");
  t->add_option("--tokenizer-reasons", f->o.tokenizer_reasons,
                "A reasons shard whose texts the tokenizer also learns from, beside the training prompts (e.g. a "
                "model pretrained without reasoning that a later --init fine-tune gives reasoning: prose then gets "
                "tokens of its own)");
  t->add_option("--reason-dropout", f->o.reason_dropout,
                "Joint training with and without the Navigator: each training example's reasoning is left out with "
                "this probability (drawn once per example from --seed), so one model predicts with --reason and "
                "with --no-reason; validation keeps every text")
      ->capture_default_str();
  t->add_option("--max-step-m", f->max_step_m,
                "Step bound saved in config.json for predict (--model lm): no decoded waypoint more than this many "
                "meters from the one before (the first from the ego origin); with --target actions, no step whose "
                "speeds (the clip's, integrated) allow more. Warns when the training clips' own truth exceeds it on "
                "more than 1 % of them")
      ->capture_default_str();
  t->add_option("--dist-timeout", f->dist_timeout_s,
                "Data-parallel runs (torchrun's RANK / WORLD_SIZE / MASTER_ADDR / MASTER_PORT, or srun's "
                "SLURM_PROCID / SLURM_NTASKS): seconds a rank waits for the others before it fails")
      ->capture_default_str();
}

// predict
struct PredictFlags {
  driver::PredictOptions o;
  std::string select = "risk", device = "cpu", decoder = "shared-prefix";
  double max_step_m = 0;
  CLI::Option* max_step_flag = nullptr;
  CLI::Option* select_flag = nullptr;
  std::vector<std::string> models;
};

Result<driver::PredictOptions> PredictOptionsFrom(const PredictFlags& f) {
  driver::PredictOptions o = f.o;
  if (!f.models.empty()) {
    o.model_dir = f.models.front();
    o.ensemble.assign(f.models.begin() + 1, f.models.end());
  }
  NAVI_ASSIGN_OR_RETURN(o.select, driver::ParseSelection(f.select));
  NAVI_ASSIGN_OR_RETURN(o.device, driver::ParseDevice(f.device));
  NAVI_ASSIGN_OR_RETURN(o.decoder, driver::ParseDecoder(f.decoder));
  if (f.max_step_flag->count() > 0) o.max_step_m = f.max_step_m;
  if (f.select_flag->count() > 0 && o.samples == 0) {
    return Status::InvalidArgument("--select {} chooses candidates from --samples M; without --samples there is "
                                   "nothing to choose from (give --samples, or drop --select)",
                                   f.select);
  }
  NAVI_RETURN_IF_ERROR(o.Check());
  return o;
}

Status RunPredict(const PredictFlags& f) {
  NAVI_ASSIGN_OR_RETURN(const driver::PredictOptions o, PredictOptionsFrom(f));
  std::vector<FlagPath> inputs;
  for (const std::string& m : f.models) inputs.push_back({"--model", m});
  AddInputs(o.shards, "--", &inputs);
  NAVI_RETURN_IF_ERROR(CheckOutputsDistinct({{"--out", o.out_path}}, inputs));
  NAVI_ASSIGN_OR_RETURN(const driver::PredictSummary s, driver::Predict(o));
  std::printf("%s\n", DumpSpaced(driver::PredictSummaryJson(s)).c_str());
  return Status::Ok();
}

void AddPredictFlags(CLI::App* p, PredictFlags* f) {
  p->add_option("--model", f->models,
                "Model directory. Given more than once (with --samples): an ensemble of the same recipe trained with "
                "other --seed, whose models each decode their share of a clip's samples; the candidates are chosen "
                "from them all and scored under the mixture (log of the models' mean probability)");
  AddShardFlags(p, &f->o.shards, false);
  p->add_option("--out", f->o.out_path, "Predictions shard to write");
  p->add_option("--k", f->o.k, "Candidates per clip")->capture_default_str();
  p->add_flag("--greedy-first,!--no-greedy-first", f->o.greedy_first, "Candidate 0 is the greedy decode")->capture_default_str();
  p->add_option("--samples", f->o.samples,
                "Decode M >= K samples per clip and write K candidates chosen from them: candidate 0 their "
                "coordinate-wise median, 1..K-1 by --select (replaces --greedy-first; 0: off)")
      ->capture_default_str();
  f->select_flag = p->add_option("--select", f->select,
                "With --samples: risk = the K-1 candidates (from the cluster means and the samples) that lower the "
                "mean at-time L2 at 1/2/3 s the samples expect when each, as the truth, picks its nearest by ADE "
                "(4-6 s are not charged and come out worse), then (waypoint targets) each one's first 3 s the "
                "geometric median of the samples that pick it; clusters = the means of the other clusters of a "
                "k-means that holds the median as one center")
      ->capture_default_str();
  p->add_option("--temperature", f->o.temperature, "Sampling temperature")->capture_default_str();
  p->add_option("--top-p", f->o.top_p, "Nucleus mass")->capture_default_str();
  p->add_flag("--constrained,!--unconstrained", f->o.constrained, "Grammar-constrained decoding")->capture_default_str();
  f->max_step_flag = p->add_option(
      "--max-step-m", f->max_step_m,
      "Step bound of the constrained decode: a drawn token that would take a waypoint more than this many meters "
      "from the one before (the first from the ego origin; --target actions: a step its speeds allow) is drawn "
      "again among those that do not, and the greedy row takes the best of those. Default: the model's "
      "(config.json decode.max_step_m; none for a model trained before the bound, with a warning). Hits are "
      "counted on stderr, in the JSON line and per clip in the shard's bound_hits column");
  p->add_option("--batch-size", f->o.batch_size,
                "Clips per decoding batch (0: about 48 decoded rows on the CPU, e.g. 8 clips at --k 6 and one at "
                "--samples 96, so that a batch's keys / values stay in cache; about 768 on a GPU). Any size draws the "
                "same way; the padding of a batch's prompts moves the logits in their last bits, which once in a "
                "while changes a draw")
      ->capture_default_str();
  p->add_option("--stride", f->o.stride, "Predict every n-th clip")->capture_default_str();
  p->add_flag("--no-reason", f->o.no_reason,
              "Leave the reasoning out of the prompt although the model was trained with it (a model trained with "
              "--reason-dropout drives with the text and without it); --reasons is then not needed");
  p->add_option("--seed", f->o.seed, "Sampling seed")->capture_default_str();
  p->add_option("--threads", f->o.threads,
                "Decoding threads: that many --batch-size batches of clips decode at once, one core each; the "
                "candidates are the same whatever the count (0: one per core)")
      ->capture_default_str();
  p->add_option("--device", f->device, "cpu or cuda")->capture_default_str();
  p->add_option("--decoder", f->decoder,
                "shared-prefix: a prompt's keys / values attended to once for all its rows; reference: repeated "
                "for every row, the model's own forward pass (the first implementation's way, several times slower; "
                "also what --device cuda runs)")
      ->capture_default_str();
}

// export
struct ExportFlags {
  driver::ShardPaths paths;
  driver::PromptOptions prompt;
  std::string target = "waypoints", reason_from = "own", out;
};

Status RunExport(ExportFlags& f) {
  NAVI_ASSIGN_OR_RETURN(f.prompt.target, driver::ParseTarget(f.target));
  NAVI_ASSIGN_OR_RETURN(f.prompt.reason_from, driver::ParseReasonFrom(f.reason_from));
  if (f.out.empty()) return Status::InvalidArgument("--out is required");
  std::vector<FlagPath> inputs;
  AddInputs(f.paths, "--", &inputs);
  NAVI_RETURN_IF_ERROR(CheckOutputsDistinct({{"--out", f.out}}, inputs));
  NAVI_ASSIGN_OR_RETURN(auto examples, driver::AssembleExamples(f.paths, f.prompt, true));
  NAVI_RETURN_IF_ERROR(driver::WriteChatJsonl(examples, f.out));
  log::Info("wrote {} examples to {}", examples.size(), f.out);
  return Status::Ok();
}

void AddExport(cli::Tool& tool, ExportFlags* f) {
  CLI::App* e = tool.AddSubcommand("export", "Write the examples as chat-format JSONL (system / user / assistant)",
                                   [f]() { return RunExport(*f); });
  AddShardFlags(e, &f->paths, true);
  AddPromptFlags(e, &f->prompt, &f->target, &f->reason_from);
  e->add_option("--out", f->out, "JSONL file to write");
}

void AddSplit(cli::Tool& tool, clip::SceneSplitOptions* split) {
  CLI::App* sp = tool.AddSubcommand("split", "Split row-aligned shards by scene into OUT/train_* and OUT/val_*",
                                    [split]() -> Status {
                                      NAVI_RETURN_IF_ERROR(CheckSplitPaths(*split));
                                      return clip::SplitByScene(*split);
                                    });
  sp->add_option("shards", split->shards, "Shards, the clips shard first")->required();
  sp->add_option("--out-dir", split->out_dir, "Output directory")->required();
  sp->add_option("--val-scenes", split->num_val_scenes, "Scenes held out")->capture_default_str();
  sp->add_option("--seed", split->seed, "Shuffle seed")->capture_default_str();
  sp->add_option("--folds", split->folds,
                 "K-fold by scene: the shuffled scenes cut into K folds, validation = --fold (run it for --fold 0 .. "
                 "K-1 and every scene is scored out of fold once); replaces --val-scenes");
  sp->add_option("--fold", split->fold, "Which fold is validation, 0 .. --folds - 1")->capture_default_str();
  sp->add_option("--val-scenes-of", split->val_scenes_of,
                 "A clips shard whose scenes are validation (e.g. the scenes another evaluation scores: train on the "
                 "rest); replaces --val-scenes");
}

void AddScore(cli::Tool& tool, driver::ScoreOptions* score) {
  CLI::App* sc = tool.AddSubcommand(
      "score", "L2 of a predictions shard (single and min-of-K, both conventions) and CV", [score]() -> Status {
        NAVI_RETURN_IF_ERROR(CheckOutputsDistinct({{"--out", score->out_path}}, {{"--clips", score->clips_path},
                                                                                {"--predictions", score->predictions_path}}));
        NAVI_ASSIGN_OR_RETURN(const std::string text, driver::ScorePredictions(*score));
        std::fputs(text.c_str(), stdout);
        return Status::Ok();
      });
  sc->add_option("--clips", score->clips_path, "Clips shard (ground truth)");
  sc->add_option("--predictions", score->predictions_path, "Predictions shard");
  sc->add_option("--out", score->out_path, "JSON file to write");
}

}  // namespace

int main(int argc, char** argv) {
  cli::Tool tool("driver-sft",
                 "Train the NaviDriveVLM Driver (decoder-only transformer, or --model mlp) and sample trajectories.\n"
                 "Examples:\n"
                 "  driver-sft train --clips C --commands K --reasons R --preset small --out model/\n"
                 "  driver-sft predict --model model/ --clips C --commands K --reasons R --k 6 --out predictions.arrow");

  TrainFlags train;
  AddTrainFlags(tool.AddSubcommand("train", "Train a Driver model into --out", [&] { return RunTrain(train); }), &train);
  PredictFlags predict;
  AddPredictFlags(tool.AddSubcommand("predict", "Sample K trajectories per clip into a predictions shard",
                                     [&] { return RunPredict(predict); }),
                  &predict);
  ExportFlags export_flags;
  AddExport(tool, &export_flags);
  clip::SceneSplitOptions split;
  AddSplit(tool, &split);
  driver::ScoreOptions score;
  AddScore(tool, &score);
  return tool.Run(argc, argv);
}
