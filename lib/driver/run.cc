// Training and prediction loops of the Driver (torch).
#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <random>
#include <sstream>

#include "action/kinematics.h"
#include "driver/consensus.h"
#include "driver/grammar.h"
#include "driver/tfevents.h"
#include "driver/tokenizer.h"
#include "shard/builder.h"
#include "shard/declared.h"
#include "shard/writer.h"
#include "util/file.h"
#include "util/hash.h"
#include "util/logging.h"
#include "util/progress.h"
// after the navidrive headers (see model.h)
#include "driver/model.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace navidrive::driver {

namespace fs = std::filesystem;

bool TrainOptions::Check(std::string* why) const {
  if (train.clips.empty()) return *why = "--clips is required", false;
  if (out_dir.empty()) return *why = "--out is required", false;
  if (epochs < 1) return *why = "--epochs must be >= 1", false;
  if (grad_accum < 1 || batch_size < 1) return *why = "--grad-accum and --batch-size must be >= 1", false;
  if (!(lr > 0) || !(weight_decay >= 0) || !(clip_norm > 0)) return *why = "--lr, --clip must be > 0, --weight-decay >= 0", false;
  if (warmup_frac < 0 || warmup_frac >= 1 || min_lr_frac < 0 || min_lr_frac > 1) {
    return *why = "--warmup-frac must be in [0, 1) and --min-lr-frac in [0, 1]", false;
  }
  if (prompt.reason && train.reasons.empty() && model.kind == "lm") {
    return *why = "--reasons is required with --reason (or pass --no-reason)", false;
  }
  if (prompt.command && train.commands.empty()) return *why = "--commands is required with --command (or pass --no-command)", false;
  if (model.kind == "mlp" && train.commands.empty()) return *why = "--model mlp needs --commands (its one-hot input)", false;
  if (prompt.target == Target::kActions && train.actions.empty()) return *why = "--actions is required with --target actions", false;
  if (device != "cpu" && device != "cuda") return *why = "--device must be cpu or cuda", false;
  if (!init_dir.empty() && model.kind != "lm") return *why = "--init needs --model lm", false;
  return model.Check(why);
}

bool PredictOptions::Check(std::string* why) const {
  if (model_dir.empty()) return *why = "--model is required", false;
  if (shards.clips.empty()) return *why = "--clips is required", false;
  if (out_path.empty()) return *why = "--out is required", false;
  if (k < 1 || k > 64) return *why = "--k must be in [1, 64]", false;
  if (samples != 0 && (samples < k || samples > 256)) return *why = "--samples must be 0 or in [--k, 256]", false;
  if (!(temperature > 0) || !(top_p > 0) || top_p > 1) return *why = "--temperature must be > 0 and --top-p in (0, 1]", false;
  if (batch_size < 1 || stride < 1) return *why = "--batch-size and --stride must be >= 1", false;
  if (device != "cpu" && device != "cuda") return *why = "--device must be cpu or cuda", false;
  return true;
}

namespace {

Result<torch::Device> PickDevice(const std::string& name) {
  if (name == "cuda") {
    if (!torch::cuda::is_available()) return Status::InvalidArgument("--device cuda: this libtorch build sees no CUDA device");
    return torch::Device(torch::kCUDA);
  }
  return torch::Device(torch::kCPU);
}

// Torch allocates and frees activation-sized blocks at every step; glibc returns blocks above
// its mmap threshold to the kernel at once, so every step paid page faults on fresh pages (a
// fifth of training time was system time). Keep them in the heap for reuse instead.
void KeepLargeAllocationsInTheHeap() {
  static const bool once = [] {
    mallopt(M_MMAP_THRESHOLD, 512 << 20);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    return true;
  }();
  (void)once;
}

// One encoded example: ids with the prefix slots (visual, then ego, after <s>) and where the
// target starts.
struct Encoded {
  std::vector<int> ids;
  int visual_begin = -1;  // index of the first visual slot, -1 when none
  int ego_begin = -1;     // index of the first ego slot, -1 when none
  int ego_end = -1;
  int target_begin = 0;   // first target token (ids[target_begin - 1] is <assistant>)
  int example = 0;
};

struct Encoder {
  const Tokenizer* tok;
  const ModelConfig* model;
  bool image;
  int64_t truncated = 0;

  // Prompt ids: <s> [visual slots] [ego slots] system "\n" [reasoning] user <assistant>. The reasoning is cut
  // first when the prompt plus `reserve` target tokens would not fit the context.
  Result<Encoded> Prompt(const Example& e, int reserve) {
    Encoded out;
    out.ids.push_back(Tokenizer::kBos);
    if (image) {
      out.visual_begin = 1;
      for (int i = 0; i < model->visual_tokens; ++i) out.ids.push_back(Tokenizer::kPad);
    }
    if (model->ego_tokens > 0) {
      out.ego_begin = static_cast<int>(out.ids.size());
      for (int i = 0; i < model->ego_tokens; ++i) out.ids.push_back(Tokenizer::kPad);
      out.ego_end = static_cast<int>(out.ids.size());
    }
    std::vector<int> sys = tok->Encode(e.system + "\n");
    std::vector<int> reason = e.reasoning.empty() ? std::vector<int>{} : tok->Encode("Navigator reasoning:\n" + e.reasoning + "\n");
    std::vector<int> user = tok->Encode(e.user);
    const int64_t fixed = static_cast<int64_t>(out.ids.size() + sys.size() + user.size()) + 1 + reserve;
    if (fixed + static_cast<int64_t>(reason.size()) > model->context) {
      const int64_t room = model->context - fixed;
      if (room < 0) {
        return Status::InvalidData(
            "token {}: the prompt without reasoning is {} tokens, {} with the target, over the context of {}", e.token,
            fixed - reserve, fixed, model->context);
      }
      reason.resize(room);
      ++truncated;
    }
    for (auto* v : {&sys, &reason, &user}) out.ids.insert(out.ids.end(), v->begin(), v->end());
    out.ids.push_back(Tokenizer::kSep);
    out.target_begin = static_cast<int>(out.ids.size());
    return out;
  }

  Result<Encoded> Full(const Example& e) {
    std::vector<int> target = tok->Encode(e.target);
    target.push_back(Tokenizer::kEos);
    ASSIGN_OR_RETURN(Encoded out, Prompt(e, static_cast<int>(target.size())));
    out.ids.insert(out.ids.end(), target.begin(), target.end());
    return out;
  }
};

// CAM_FRONT, resized with OpenCV, as a [3, H, W] float tensor in [-0.5, 0.5].
Result<torch::Tensor> LoadImage(const std::string& path, const ModelConfig& c) {
  cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
  if (img.empty()) return Status::NotFound("cannot read image {}", path);
  cv::Mat resized, rgb;
  cv::resize(img, resized, cv::Size(c.image_w, c.image_h), 0, 0, cv::INTER_AREA);
  cv::cvtColor(resized, rgb, cv::COLOR_BGR2RGB);
  auto t = torch::from_blob(rgb.data, {c.image_h, c.image_w, 3}, torch::kUInt8).clone();
  return t.permute({2, 0, 1}).to(torch::kFloat32).div(255.0).sub(0.5);
}

Result<std::vector<torch::Tensor>> LoadImages(const std::vector<Example>& examples, const ModelConfig& c) {
  std::vector<torch::Tensor> out;
  out.reserve(examples.size());
  for (const Example& e : examples) {
    auto t = LoadImage(e.image_path, c);
    if (!t.ok()) return t.status().WithContext("token " + e.token);
    out.push_back(std::move(t).value());
  }
  return out;
}

// The numeric ego features of the examples [N, kNumEgoFeatures] (the ego-MLP's input and the ego
// encoder's), with the command one-hot zeroed when `with_command` is off (so --no-command hides
// it from the ego encoder as well as from the text).
torch::Tensor EgoFeatures(const std::vector<Example>& ex, bool with_command = true) {
  std::vector<float> f;
  f.reserve(ex.size() * kNumEgoFeatures);
  for (const Example& e : ex) {
    for (int i = 0; i < kNumEgoFeatures; ++i) {
      f.push_back(i >= kCommandFeatureBegin && !with_command ? 0.0f : static_cast<float>(e.ego[i]));
    }
  }
  return torch::from_blob(f.data(), {static_cast<int64_t>(ex.size()), kNumEgoFeatures}, torch::kFloat32).clone();
}

// What a batch's prefix slots are filled from, indexed by Encoded::example (either may be null).
struct PrefixInputs {
  const std::vector<torch::Tensor>* images = nullptr;
  const torch::Tensor* ego = nullptr;  // [N, kNumEgoFeatures]
};

// A left-padded batch: ids / pos [B, T], key_valid [B, T], prefix slots and their inputs.
struct Batch {
  torch::Tensor ids, pos, valid, targets, target_index;
  Prefix prefix;
  int64_t tokens = 0;
  int64_t target_tokens = 0;
};

Batch MakeBatch(const std::vector<const Encoded*>& rows, const PrefixInputs& inputs, bool with_targets) {
  const int64_t B = static_cast<int64_t>(rows.size());
  int64_t T = 0;
  for (const Encoded* r : rows) T = std::max<int64_t>(T, static_cast<int64_t>(r->ids.size()));
  std::vector<int64_t> ids(B * T, Tokenizer::kPad), pos(B * T, 0);
  std::vector<uint8_t> valid(B * T, 0), vis(B * T, 0), ego(B * T, 0);
  std::vector<int64_t> tgt_index, tgt;
  Batch b;
  for (int64_t i = 0; i < B; ++i) {
    const auto& r = *rows[i];
    const int64_t n = static_cast<int64_t>(r.ids.size()), pad = T - n;
    for (int64_t j = 0; j < n; ++j) {
      ids[i * T + pad + j] = r.ids[j];
      pos[i * T + pad + j] = j;
      valid[i * T + pad + j] = 1;
      if (r.visual_begin >= 0 && j >= r.visual_begin && j < r.visual_begin + 8) vis[i * T + pad + j] = 1;
      if (r.ego_begin >= 0 && j >= r.ego_begin && j < r.ego_end) ego[i * T + pad + j] = 1;
    }
    b.tokens += n;
    if (with_targets) {
      // hidden state at position p predicts ids[p + 1]
      for (int64_t j = r.target_begin; j < n; ++j) {
        tgt_index.push_back(i * T + pad + j - 1);
        tgt.push_back(r.ids[j]);
      }
    }
  }
  auto l = torch::TensorOptions().dtype(torch::kLong);
  b.ids = torch::from_blob(ids.data(), {B, T}, l).clone();
  b.pos = torch::from_blob(pos.data(), {B, T}, l).clone();
  b.valid = torch::from_blob(valid.data(), {B, T}, torch::kUInt8).clone().to(torch::kBool);
  if (inputs.images != nullptr) {
    b.prefix.is_visual = torch::from_blob(vis.data(), {B, T}, torch::kUInt8).clone().to(torch::kBool);
    std::vector<torch::Tensor> imgs;
    for (const Encoded* r : rows) imgs.push_back((*inputs.images)[r->example]);
    b.prefix.images = torch::stack(imgs);
  }
  if (inputs.ego != nullptr && rows[0]->ego_begin >= 0) {
    b.prefix.is_ego = torch::from_blob(ego.data(), {B, T}, torch::kUInt8).clone().to(torch::kBool);
    std::vector<int64_t> idx;
    for (const Encoded* r : rows) idx.push_back(r->example);
    b.prefix.ego = inputs.ego->index_select(0, torch::from_blob(idx.data(), {B}, l).clone());
  }
  if (with_targets) {
    b.target_index = torch::from_blob(tgt_index.data(), {static_cast<int64_t>(tgt_index.size())}, l).clone();
    b.targets = torch::from_blob(tgt.data(), {static_cast<int64_t>(tgt.size())}, l).clone();
    b.target_tokens = static_cast<int64_t>(tgt.size());
  }
  return b;
}

void ToDevice(Batch* b, torch::Device d) {
  for (torch::Tensor* t : {&b->ids, &b->pos, &b->valid, &b->prefix.is_visual, &b->prefix.images, &b->prefix.is_ego,
                          &b->prefix.ego, &b->targets, &b->target_index}) {
    if (t->defined()) *t = t->to(d);
  }
}

// Summed NLL of the batch's target tokens.
// Logits at the positions that predict the batch's target tokens [n_targets, V].
torch::Tensor TargetLogits(DriverLM& model, const Batch& b) {
  auto h = model->Hidden(b.ids, b.pos, b.valid, b.prefix, nullptr);
  return model->Logits(h.reshape({-1, h.size(2)}).index_select(0, b.target_index));
}

torch::Tensor SumNll(DriverLM& model, const Batch& b) {
  return torch::nn::functional::cross_entropy(
      TargetLogits(model, b), b.targets, torch::nn::functional::CrossEntropyFuncOptions().reduction(torch::kSum));
}

// log p(target tokens) of each row of a batch made with targets, under the raw model distribution
// (what the sampler's log-prob column sums).
std::vector<double> RowLogprobs(DriverLM& model, const Batch& b) {
  auto lp = torch::log_softmax(TargetLogits(model, b), -1).gather(1, b.targets.unsqueeze(1)).squeeze(1);
  auto row = torch::div(b.target_index, b.ids.size(1), "floor");
  auto sums = torch::zeros({b.ids.size(0)}, lp.options().dtype(torch::kFloat64)).index_add_(0, row, lp.to(torch::kFloat64));
  sums = sums.to(torch::kCPU).contiguous();
  return std::vector<double>(sums.data_ptr<double>(), sums.data_ptr<double>() + sums.numel());
}

std::string Fingerprint(const std::string& config_json) { return HashBytes(config_json); }

// A saved model directory's config.json, read once: the parsed options and the text (whose hash
// is the weights' fingerprint).
struct ModelDir {
  ModelConfig model;
  PromptOptions prompt;
  std::string config_json;
  std::string tokenizer_hash;
};

Result<ModelDir> ReadModelDir(const fs::path& dir) {
  ModelDir d;
  const std::string path = (dir / "config.json").string();
  ASSIGN_OR_RETURN(d.config_json, ReadFileToString(path));
  RETURN_IF_ERROR(ParseConfigJson(path, d.config_json, &d.model, &d.prompt, &d.tokenizer_hash));
  return d;
}

// tokenizer.json of a model directory, checked against config.json's hash of its saved bytes (so
// a tokenizer written by an earlier version still matches).
Result<Tokenizer> LoadTokenizer(const fs::path& dir, const ModelDir& d) {
  const std::string path = (dir / "tokenizer.json").string();
  ASSIGN_OR_RETURN(const std::string text, ReadFileToString(path));
  if (HashBytes(text) != d.tokenizer_hash) {
    return Status::InvalidData("{}: tokenizer.json does not match the hash in config.json", dir.string());
  }
  auto tok = Tokenizer::FromJson(text);
  if (!tok.ok()) return tok.status().WithContext(path);
  return tok;
}

double LrAt(const TrainOptions& o, int64_t step, int64_t total) {
  const int64_t warm = std::max<int64_t>(1, static_cast<int64_t>(o.warmup_frac * total));
  if (step < warm) return o.lr * static_cast<double>(step + 1) / static_cast<double>(warm);
  const double p = std::min(1.0, static_cast<double>(step - warm) / std::max<int64_t>(1, total - warm));
  return o.lr * (o.min_lr_frac + (1 - o.min_lr_frac) * 0.5 * (1 + std::cos(M_PI * p)));
}

void SetLr(torch::optim::Optimizer& opt, double lr) {
  for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamWOptions&>(g.options()).lr(lr);
}

std::unique_ptr<torch::optim::AdamW> MakeOptimizer(torch::nn::Module& m, const TrainOptions& o) {
  std::vector<torch::Tensor> decay, no_decay;
  for (const auto& p : m.named_parameters()) {
    (p.value().dim() >= 2 && p.key().find("pos_emb") == std::string::npos ? decay : no_decay).push_back(p.value());
  }
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(decay, std::make_unique<torch::optim::AdamWOptions>(
                                 torch::optim::AdamWOptions(o.lr).betas({0.9, 0.95}).weight_decay(o.weight_decay)));
  groups.emplace_back(no_decay, std::make_unique<torch::optim::AdamWOptions>(
                                    torch::optim::AdamWOptions(o.lr).betas({0.9, 0.95}).weight_decay(0.0)));
  return std::make_unique<torch::optim::AdamW>(groups, torch::optim::AdamWOptions(o.lr));
}

// metrics.csv rows kept from a previous run up to epoch `keep_through` (resume).
std::string KeptMetrics(const std::string& path, int keep_through) {
  std::ifstream in(path);
  std::string line, out;
  bool header = true;
  while (std::getline(in, line)) {
    if (header) {
      header = false;
      continue;
    }
    if (std::atoi(line.c_str()) <= keep_through) out += line + "\n";
  }
  return out;
}

constexpr char kMetricsHeader[] = "epoch,step,kind,lr,loss,target_tokens,tokens_per_s\n";

double UnixNow() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }

// metrics.csv, and beside it the same rows as a TensorBoard event file; row_times[i]: when data
// row i was written.
Status WriteMetrics(const std::string& out_dir, const std::string& csv, double start_time,
                    const std::vector<double>& row_times) {
  RETURN_IF_ERROR(WriteFileAtomic((fs::path(out_dir) / "metrics.csv").string(), csv));
  return WriteEventFile(out_dir, start_time, csv, row_times);
}

Status CheckedLoss(double loss, int epoch, int64_t step, int64_t micro, const std::vector<const Encoded*>& rows,
                   const std::vector<Example>& examples) {
  if (std::isfinite(loss)) return Status::Ok();
  std::string toks;
  for (const Encoded* r : rows) toks += (toks.empty() ? "" : ",") + examples[r->example].token;
  return Status::Internal(
      "non-finite loss {} at epoch {}, optimizer step {}, micro-batch {} (tokens {}); stopping — lower --lr or check "
      "the inputs",
      loss, epoch + 1, step, micro, toks);
}

// ---- the ego-MLP baseline ----

// Input normalization of the ego features (the MLP's and the ego encoder's): continuous features
// by the training set's mean / std (a floor of 0.01 keeps a feature constant in training from
// blowing up elsewhere); the command one-hot stays as it is, so a command absent from training
// reads as 1, not as (1 - 0) / floor.
void SetEgoNormalization(const torch::Tensor& train_features, torch::Tensor& mean, torch::Tensor& std) {
  torch::NoGradGuard g;
  auto m = train_features.mean(0);
  auto s = train_features.size(0) > 1 ? train_features.std(0).clamp_min(1e-2) : torch::ones_like(m);
  m.slice(0, kCommandFeatureBegin, kNumEgoFeatures).zero_();
  s.slice(0, kCommandFeatureBegin, kNumEgoFeatures).fill_(1.0);
  mean.copy_(m);
  std.copy_(s);
}

torch::Tensor EgoTargets(const std::vector<Example>& ex) {
  std::vector<float> f;
  for (const Example& e : ex) {
    for (int i = 0; i < kNumFuture; ++i) f.push_back(static_cast<float>(e.wp_future[3 * i])), f.push_back(static_cast<float>(e.wp_future[3 * i + 1]));
  }
  return torch::from_blob(f.data(), {static_cast<int64_t>(ex.size()), 2 * kNumFuture}, torch::kFloat32).clone();
}

Result<TrainSummary> TrainMlp(const TrainOptions& o, const std::vector<Example>& train, const std::vector<Example>& val,
                              const std::string& config_json) {
  TrainSummary sum;
  torch::manual_seed(o.seed);
  EgoMlp model(o.model);
  auto x = EgoFeatures(train), y = EgoTargets(train);
  {
    torch::NoGradGuard g;
    SetEgoNormalization(x, model->in_mean, model->in_std);
    model->out_scale.copy_(y.abs().mean(0).clamp_min(0.1));
  }
  sum.parameters = CountParameters(*model);
  sum.examples = static_cast<int64_t>(train.size());
  auto opt = MakeOptimizer(*model, o);
  const int64_t n = x.size(0), bs = std::max(1, o.batch_size);
  const int64_t steps_per_epoch = (n + bs - 1) / bs, total = steps_per_epoch * o.epochs;
  std::string csv = kMetricsHeader;
  const double start_time = UnixNow();
  std::vector<double> row_times;
  std::mt19937_64 rng(o.seed);
  const auto t0 = std::chrono::steady_clock::now();
  int64_t step = 0;
  for (int epoch = 0; epoch < o.epochs; ++epoch) {
    std::vector<int64_t> perm(n);
    std::iota(perm.begin(), perm.end(), 0);
    std::shuffle(perm.begin(), perm.end(), rng);
    auto idx = torch::from_blob(perm.data(), {n}, torch::kLong).clone();
    double epoch_loss = 0;
    for (int64_t s = 0; s < steps_per_epoch; ++s, ++step) {
      auto bi = idx.slice(0, s * bs, std::min(n, (s + 1) * bs));
      auto pred = model->forward(x.index_select(0, bi));
      // Mean Euclidean error per waypoint: the metric itself.
      auto diff = (pred - y.index_select(0, bi)).view({-1, kNumFuture, 2});
      auto loss = (diff.pow(2).sum(-1) + 1e-6).sqrt().mean();
      opt->zero_grad();
      loss.backward();
      torch::nn::utils::clip_grad_norm_(model->parameters(), o.clip_norm);
      const double lr = LrAt(o, step, total);
      SetLr(*opt, lr);
      opt->step();
      const double l = loss.item<double>();
      if (!std::isfinite(l)) return Status::Internal("non-finite MLP loss at epoch {}, step {}", epoch + 1, step);
      sum.step_losses.push_back(l);
      epoch_loss += l;
      csv += fmt::format("{},{},train,{:.6g},{:.6f},{},\n", epoch + 1, step, lr, l, bi.size(0));
      row_times.push_back(UnixNow());
    }
    std::string val_text;
    if (!val.empty()) {
      torch::NoGradGuard g;
      auto d = (model->forward(EgoFeatures(val)) - EgoTargets(val)).view({-1, kNumFuture, 2});
      const double vl = d.pow(2).sum(-1).sqrt().mean().item<double>();
      sum.val_losses.push_back(vl);
      csv += fmt::format("{},{},val,,{:.6f},,\n", epoch + 1, step, vl);
      row_times.push_back(UnixNow());
      val_text = fmt::format(", val ADE {:.3f} m", vl);
    }
    if ((epoch + 1) % std::max(1, o.epochs / 10) == 0 || epoch + 1 == o.epochs) {
      log::Info("mlp epoch {}/{}: train ADE {:.3f} m{}", epoch + 1, o.epochs, epoch_loss / steps_per_epoch, val_text);
    }
  }
  sum.steps = step;
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  RETURN_IF_ERROR(WriteMetrics(o.out_dir, csv, start_time, row_times));
  RETURN_IF_ERROR(SaveCheckpoint((fs::path(o.out_dir) / "model.pt").string(), *model, Fingerprint(config_json), nullptr,
                                 o.epochs, step));
  return sum;
}

}  // namespace

Result<TrainSummary> Train(const TrainOptions& o) {
  KeepLargeAllocationsInTheHeap();
  std::string why;
  if (!o.Check(&why)) return Status::InvalidArgument("{}", why);
  ASSIGN_OR_RETURN(const torch::Device device, PickDevice(o.device));
  if (o.threads > 0) torch::set_num_threads(o.threads);
  PromptOptions prompt = o.prompt;
  prompt.image = o.model.image;
  if (o.model.kind == "mlp") prompt.reason = false, prompt.image = false, prompt.target = Target::kWaypoints;
  AssembleStats st;
  ASSIGN_OR_RETURN(std::vector<Example> train, AssembleExamples(o.train, prompt, true, &st));
  std::vector<Example> val;
  if (!o.val.clips.empty()) {
    ShardPaths vp = o.val;
    if (vp.dataroot.empty()) vp.dataroot = o.train.dataroot;
    ASSIGN_OR_RETURN(val, AssembleExamples(vp, prompt, true));
  }
  fs::create_directories(o.out_dir);
  if (!o.export_jsonl.empty()) RETURN_IF_ERROR(WriteChatJsonl(train, o.export_jsonl));
  log::Info("{} training examples{}", train.size(), val.empty() ? "" : fmt::format(", {} validation", val.size()));

  const std::string tok_path = (fs::path(o.out_dir) / "tokenizer.json").string();
  const std::string cfg_path = (fs::path(o.out_dir) / "config.json").string();
  if (o.model.kind == "mlp") {
    const std::string cfg = ConfigJson(o.model, prompt, "");
    RETURN_IF_ERROR(WriteFileAtomic(cfg_path, cfg));
    return TrainMlp(o, train, val, cfg);
  }

  // Tokenizer: trained on the training corpus (deterministic), the saved one on --resume, or the
  // --init model's (with its model config and, below, its weights).
  Tokenizer tok;
  ModelConfig mc = o.model;
  std::string init_cfg;
  if (!o.init_dir.empty()) {
    auto init = ReadModelDir(o.init_dir);
    if (!init.ok()) return init.status().WithContext("--init");
    mc = init->model;
    init_cfg = init->config_json;
    if (mc.kind != "lm") return Status::InvalidArgument("--init {}: not a Driver LM (kind {})", o.init_dir, mc.kind);
    if (prompt.image != mc.image) {
      return Status::InvalidArgument("--init {}: the model was trained {} the image encoder; --image must match",
                                     o.init_dir, mc.image ? "with" : "without");
    }
    auto init_tok = LoadTokenizer(o.init_dir, *init);
    if (!init_tok.ok()) return init_tok.status().WithContext("--init");
    tok = std::move(init_tok).value();
    // saved as this version writes it: config.json below hashes these bytes
    RETURN_IF_ERROR(tok.Save(tok_path));
  } else if (o.resume && fs::exists(tok_path)) {
    ASSIGN_OR_RETURN(tok, Tokenizer::Load(tok_path));
  } else {
    std::vector<std::string> corpus;
    for (const Example& e : train) {
      corpus.push_back(e.system);
      if (!e.reasoning.empty()) corpus.push_back(e.reasoning);
      corpus.push_back(e.user);
      corpus.push_back(e.target);
    }
    ASSIGN_OR_RETURN(const NumberTokens numbers, ParseNumberTokens(o.model.numbers));
    ASSIGN_OR_RETURN(tok, Tokenizer::Train(corpus, o.model.vocab_size, numbers));
    RETURN_IF_ERROR(tok.Save(tok_path));
  }
  mc.vocab_size = tok.vocab_size();
  const std::string cfg = ConfigJson(mc, prompt, HashBytes(tok.ToJson()));
  if (o.resume && fs::exists(cfg_path)) {
    ASSIGN_OR_RETURN(const std::string old, ReadFileToString(cfg_path));
    if (old != cfg) {
      return Status::InvalidArgument("--resume: {} was written with other model or prompt options than these", cfg_path);
    }
  }
  RETURN_IF_ERROR(WriteFileAtomic(cfg_path, cfg));
  const std::string fingerprint = Fingerprint(cfg);

  Encoder enc{&tok, &mc, prompt.image};
  std::vector<Encoded> train_enc, val_enc;
  for (size_t i = 0; i < train.size(); ++i) {
    ASSIGN_OR_RETURN(Encoded e, enc.Full(train[i]));
    e.example = static_cast<int>(i);
    train_enc.push_back(std::move(e));
  }
  const int64_t truncated_train = enc.truncated;
  for (size_t i = 0; i < val.size(); ++i) {
    ASSIGN_OR_RETURN(Encoded e, enc.Full(val[i]));
    e.example = static_cast<int>(i);
    val_enc.push_back(std::move(e));
  }
  if (enc.truncated > 0) {
    log::Warn("{} of {} prompts were longer than the context of {} tokens: their reasoning was truncated",
              enc.truncated, train.size() + val.size(), mc.context);
  }
  std::vector<torch::Tensor> train_img, val_img;
  if (prompt.image) {
    ASSIGN_OR_RETURN(train_img, LoadImages(train, mc));
    ASSIGN_OR_RETURN(val_img, LoadImages(val, mc));
  }
  const torch::Tensor train_ego = EgoFeatures(train, prompt.command), val_ego = EgoFeatures(val, prompt.command);
  const PrefixInputs train_in{prompt.image ? &train_img : nullptr, mc.ego_tokens > 0 ? &train_ego : nullptr};
  const PrefixInputs val_in{prompt.image ? &val_img : nullptr, mc.ego_tokens > 0 ? &val_ego : nullptr};

  torch::manual_seed(o.seed);
  DriverLM model(mc);
  // the training set's statistics (a --resume replaces them with the checkpoint's, the same)
  if (mc.ego_tokens > 0) SetEgoNormalization(train_ego, model->ego_encoder->in_mean, model->ego_encoder->in_std);
  if (!o.init_dir.empty()) {
    // weights and the ego normalization the init model was trained with
    RETURN_IF_ERROR(LoadCheckpoint((fs::path(o.init_dir) / "model.pt").string(), *model, Fingerprint(init_cfg), nullptr,
                                   nullptr, nullptr)
                        .WithContext("--init"));
    log::Info("initialized from {}", o.init_dir);
  }
  model->to(device);
  auto opt = MakeOptimizer(*model, o);
  TrainSummary sum;
  sum.parameters = CountParameters(*model);
  sum.examples = static_cast<int64_t>(train.size());
  sum.truncated_prompts = truncated_train;
  const int64_t n = static_cast<int64_t>(train_enc.size());
  const int64_t micro_per_epoch = (n + o.batch_size - 1) / o.batch_size;
  const int64_t steps_per_epoch = (micro_per_epoch + o.grad_accum - 1) / o.grad_accum;
  const int64_t total_steps = steps_per_epoch * o.epochs;
  int64_t mean_len = 0;
  for (const auto& e : train_enc) mean_len += static_cast<int64_t>(e.ids.size());
  log::Info("Driver LM {}: {} parameters, vocab {}, {} layers x {}, context {}; mean sequence {} tokens; {} steps of {} x {} sequences",
            mc.preset, sum.parameters, mc.vocab_size, mc.n_layers, mc.d_model, mc.context, mean_len / std::max<int64_t>(1, n),
            total_steps, o.grad_accum, o.batch_size);

  const fs::path ckpt_dir = fs::path(o.out_dir) / "checkpoints";
  fs::create_directories(ckpt_dir);
  const std::string metrics_path = (fs::path(o.out_dir) / "metrics.csv").string();
  int start_epoch = 0;
  int64_t step = 0;
  std::string csv = kMetricsHeader;
  const double start_time = UnixNow();
  std::vector<double> row_times;  // rows kept from before a resume: start_time
  if (o.resume) {
    for (int e = o.epochs; e >= 1; --e) {
      const std::string p = (ckpt_dir / fmt::format("epoch-{}.pt", e)).string();
      if (!fs::exists(p)) continue;
      int ep = 0;
      RETURN_IF_ERROR(LoadCheckpoint(p, *model, fingerprint, opt.get(), &ep, &step));
      start_epoch = ep;
      const std::string kept = KeptMetrics(metrics_path, ep);
      csv += kept;
      row_times.assign(std::count(kept.begin(), kept.end(), '\n'), start_time);
      log::Info("resumed from {} (epoch {}, step {})", p, ep, step);
      break;
    }
    if (start_epoch == 0) log::Warn("--resume: no checkpoint in {}; starting from scratch", ckpt_dir.string());
  }
  sum.start_epoch = start_epoch;

  auto eval_loss = [&](const std::vector<Encoded>& data, const PrefixInputs& inputs) -> double {
    torch::NoGradGuard g;
    model->eval();
    double nll = 0;
    int64_t count = 0;
    for (size_t i = 0; i < data.size(); i += 8) {
      std::vector<const Encoded*> rows;
      for (size_t j = i; j < std::min(data.size(), i + 8); ++j) rows.push_back(&data[j]);
      Batch b = MakeBatch(rows, inputs, true);
      ToDevice(&b, device);
      nll += SumNll(model, b).item<double>();
      count += b.target_tokens;
    }
    model->train();
    return nll / std::max<int64_t>(1, count);
  };

  const auto t0 = std::chrono::steady_clock::now();
  int64_t tokens = 0;
  bool stop = false;
  for (int epoch = start_epoch; epoch < o.epochs && !stop; ++epoch) {
    std::vector<int64_t> perm(n);
    std::iota(perm.begin(), perm.end(), 0);
    std::mt19937_64 rng(o.seed * 1000003ULL + static_cast<uint64_t>(epoch));
    std::shuffle(perm.begin(), perm.end(), rng);
    int64_t epoch_tokens = 0;
    for (const auto& e : train_enc) epoch_tokens += static_cast<int64_t>(e.ids.size());
    Progress progress(fmt::format("driver-sft epoch {}/{}", epoch + 1, o.epochs), epoch_tokens, "tokens");
    double epoch_nll = 0;
    int64_t epoch_targets = 0;
    for (int64_t s = 0; s < steps_per_epoch; ++s) {
      const int64_t m_begin = s * o.grad_accum, m_end = std::min(micro_per_epoch, m_begin + o.grad_accum);
      std::vector<std::vector<const Encoded*>> micro;
      int64_t step_targets = 0;
      for (int64_t m = m_begin; m < m_end; ++m) {
        std::vector<const Encoded*> rows;
        for (int64_t i = m * o.batch_size; i < std::min(n, (m + 1) * o.batch_size); ++i) {
          rows.push_back(&train_enc[perm[i]]);
          step_targets += static_cast<int64_t>(train_enc[perm[i]].ids.size()) - train_enc[perm[i]].target_begin;
        }
        micro.push_back(std::move(rows));
      }
      const auto ts = std::chrono::steady_clock::now();
      opt->zero_grad();
      double step_nll = 0;
      int64_t step_tokens = 0;
      for (size_t m = 0; m < micro.size(); ++m) {
        Batch b = MakeBatch(micro[m], train_in, true);
        ToDevice(&b, device);
        auto nll = SumNll(model, b);
        const double v = nll.item<double>();
        RETURN_IF_ERROR(CheckedLoss(v, epoch, step, m_begin + static_cast<int64_t>(m), micro[m], train));
        (nll / static_cast<double>(step_targets)).backward();
        step_nll += v;
        step_tokens += b.tokens;
        progress.Add(b.tokens);
      }
      const double gnorm = torch::nn::utils::clip_grad_norm_(model->parameters(), o.clip_norm);
      if (!std::isfinite(gnorm)) {
        return Status::Internal("non-finite gradient norm at epoch {}, optimizer step {}; stopping", epoch + 1, step);
      }
      const double lr = LrAt(o, step, total_steps);
      SetLr(*opt, lr);
      opt->step();
      const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
      const double loss = step_nll / static_cast<double>(step_targets);
      sum.step_losses.push_back(loss);
      csv += fmt::format("{},{},train,{:.6g},{:.6f},{},{:.1f}\n", epoch + 1, step, lr, loss, step_targets,
                         step_tokens / std::max(1e-9, secs));
      row_times.push_back(UnixNow());
      tokens += step_tokens;
      epoch_nll += step_nll;
      epoch_targets += step_targets;
      ++step;
      if (o.max_steps > 0 && step >= o.max_steps) {
        stop = true;
        break;
      }
    }
    progress.Finish();
    std::string val_text;
    if (!val_enc.empty()) {
      const double vl = eval_loss(val_enc, val_in);
      sum.val_losses.push_back(vl);
      csv += fmt::format("{},{},val,,{:.6f},,\n", epoch + 1, step, vl);
      row_times.push_back(UnixNow());
      val_text = fmt::format(", validation loss {:.4f}", vl);
    }
    log::Info("epoch {}/{}: train loss {:.4f}{}", epoch + 1, o.epochs, epoch_nll / std::max<int64_t>(1, epoch_targets),
              val_text);
    RETURN_IF_ERROR(WriteMetrics(o.out_dir, csv, start_time, row_times));
    if (!stop) {
      RETURN_IF_ERROR(SaveCheckpoint((ckpt_dir / fmt::format("epoch-{}.pt", epoch + 1)).string(), *model, fingerprint,
                                     opt.get(), epoch + 1, step));
    }
  }
  sum.steps = step;
  sum.tokens = tokens;
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  sum.tokens_per_s = tokens / std::max(1e-9, sum.seconds);
  RETURN_IF_ERROR(SaveCheckpoint((fs::path(o.out_dir) / "model.pt").string(), *model, fingerprint, nullptr, o.epochs, step));
  log::Info("trained {} steps, {} tokens in {:.1f} s ({:.0f} tokens/s); model in {}", step, tokens, sum.seconds,
            sum.tokens_per_s, o.out_dir);
  return sum;
}

// ---- prediction ----

namespace {

struct Candidate {
  std::vector<int> ids;
  int state = 0;
  bool done = false;
  double logprob = 0;
  std::mt19937_64 rng;
  bool greedy = false;
};

// The 12 (a, kappa) pairs of an action target as the waypoints they drive from rest at the
// origin with the clip's current speed.
Pairs ActionsToWaypoints(const Pairs& actions, double speed_mps) {
  std::array<action::Control, kNumFuture> controls;
  for (int i = 0; i < kNumFuture; ++i) controls[i] = {actions[2 * i], actions[2 * i + 1]};
  Pairs xy{};
  action::IntegrateXy({0, 0, 0, speed_mps}, controls, action::kDtS, xy.data());
  return xy;
}

uint64_t SeedFor(uint64_t seed, const std::string& token, int k) {
  return std::hash<std::string>{}(token) ^ (seed * 0x9E3779B97F4A7C15ULL) ^ (static_cast<uint64_t>(k + 1) * 0xBF58476D1CE4E5B9ULL);
}

// Picks the next token from raw logits: grammar mask (when constrained), temperature, top-p.
int PickToken(const float* logits, int vocab, const std::vector<int>* allowed, Candidate* c, double temperature,
              double top_p, double* logprob_raw) {
  // log-softmax of the raw model distribution, for the log-prob column
  float mx = -INFINITY;
  for (int i = 0; i < vocab; ++i) mx = std::max(mx, logits[i]);
  double z = 0;
  for (int i = 0; i < vocab; ++i) z += std::exp(static_cast<double>(logits[i] - mx));
  const double logz = mx + std::log(z);
  std::vector<std::pair<double, int>> cand;
  for (int i = 0; i < vocab; ++i) {
    if (i == Tokenizer::kPad || i == Tokenizer::kBos || i == Tokenizer::kSep) continue;
    if (allowed != nullptr && (*allowed)[i] < 0) continue;
    cand.emplace_back(logits[i], i);
  }
  if (cand.empty()) cand.emplace_back(logits[Tokenizer::kEos], Tokenizer::kEos);  // unreachable with the grammar
  int pick;
  if (c->greedy) {
    pick = std::max_element(cand.begin(), cand.end())->second;
  } else {
    double cmx = -INFINITY;
    for (auto& [l, i] : cand) cmx = std::max(cmx, l);
    double total = 0;
    for (auto& [l, i] : cand) total += (l = std::exp((l - cmx) / temperature));
    std::sort(cand.begin(), cand.end(), [](const auto& a, const auto& b) { return a.first > b.first || (a.first == b.first && a.second < b.second); });
    double cum = 0;
    size_t keep = 0;
    while (keep < cand.size()) {
      cum += cand[keep].first / total;
      ++keep;
      if (cum >= top_p) break;
    }
    double kept = 0;
    for (size_t i = 0; i < keep; ++i) kept += cand[i].first;
    const double u = std::uniform_real_distribution<double>(0, kept)(c->rng);
    double acc = 0;
    pick = cand[keep - 1].second;
    for (size_t i = 0; i < keep; ++i) {
      acc += cand[i].first;
      if (u < acc) {
        pick = cand[i].second;
        break;
      }
    }
  }
  *logprob_raw = logits[pick] - logz;
  return pick;
}

}  // namespace

Result<PredictSummary> Predict(const PredictOptions& o) {
  KeepLargeAllocationsInTheHeap();
  std::string why;
  if (!o.Check(&why)) return Status::InvalidArgument("{}", why);
  ASSIGN_OR_RETURN(const torch::Device device, PickDevice(o.device));
  if (o.threads > 0) torch::set_num_threads(o.threads);
  const fs::path dir(o.model_dir);
  ASSIGN_OR_RETURN(const ModelDir saved, ReadModelDir(dir));
  ModelConfig mc = saved.model;
  const PromptOptions& prompt = saved.prompt;
  const std::string& cfg = saved.config_json;
  ASSIGN_OR_RETURN(std::vector<Example> all, AssembleExamples(o.shards, prompt, false));
  std::vector<Example> ex;
  for (size_t i = 0; i < all.size(); i += static_cast<size_t>(o.stride)) ex.push_back(std::move(all[i]));

  ASSIGN_OR_RETURN(const shard::DeclaredSchema* declared, shard::FindDeclaredSchema("predictions"));
  shard::Schema schema = declared->ToSchema();
  using shard::DataType;
  schema.fields.push_back({"candidate_text", DataType::List(DataType::Utf8()), false, {}});
  schema.fields.push_back({"candidate_logprob", DataType::List(DataType::Float64()), false, {}});
  schema.fields.push_back({"parse_failures", DataType::Int32(), false, {}});
  shard::ShardMetadata meta = declared->BaseMetadata("driver-sft");
  meta.params_json = fmt::format(
      R"({{"subcommand":"predict","k":{},"greedy_first":{},"samples":{},"temperature":{},"top_p":{},"constrained":{},"stride":{},"seed":{},"model":"{}"}})",
      o.k, o.samples == 0 && o.greedy_first, o.samples, o.temperature, o.top_p, o.constrained, o.stride, o.seed, mc.preset);
  ASSIGN_OR_RETURN(const std::string clips_hash, HashFile(o.shards.clips));
  meta.input_hashes = {{"clips", clips_hash}, {"model", HashBytes(cfg)}};
  meta.StampOnto(&schema);
  ASSIGN_OR_RETURN(auto writer, shard::ShardWriter::Open(o.out_path, schema));
  auto& out_token = writer->column<shard::StringBuilder>("token");
  auto& out_wp = writer->column<shard::ListBuilder>("waypoints");
  auto& out_cand = out_wp.child_as<shard::FixedSizeListBuilder>();
  auto& out_text = writer->column<shard::ListBuilder>("candidate_text");
  auto& out_text_item = out_text.child_as<shard::StringBuilder>();
  auto& out_lp = writer->column<shard::ListBuilder>("candidate_logprob");
  auto& out_lp_item = out_lp.child_as<shard::NumericBuilder<double>>();
  auto& out_fail = writer->column<shard::NumericBuilder<int32_t>>("parse_failures");

  PredictSummary sum;
  const auto t0 = std::chrono::steady_clock::now();
  if (mc.kind == "mlp") {
    EgoMlp model(mc);
    RETURN_IF_ERROR(LoadCheckpoint((dir / "model.pt").string(), *model, Fingerprint(cfg), nullptr, nullptr, nullptr));
    torch::NoGradGuard g;
    model->eval();
    auto pred = model->forward(EgoFeatures(ex)).to(torch::kFloat64).contiguous();
    const double* p = pred.data_ptr<double>();
    for (size_t i = 0; i < ex.size(); ++i) {
      RETURN_IF_ERROR(out_token.Append(ex[i].token));
      out_wp.Append();
      out_cand.AppendValues(p + 24 * i);
      out_text.Append();
      out_lp.Append();
      out_fail.Append(0);
      RETURN_IF_ERROR(writer->EndRows());
    }
    sum.rows = sum.candidates = static_cast<int64_t>(ex.size());
  } else {
    ASSIGN_OR_RETURN(Tokenizer tok, LoadTokenizer(dir, saved));
    mc.vocab_size = tok.vocab_size();
    DriverLM model(mc);
    RETURN_IF_ERROR(LoadCheckpoint((dir / "model.pt").string(), *model, Fingerprint(cfg), nullptr, nullptr, nullptr));
    model->to(device);
    model->eval();
    torch::NoGradGuard g;
    const bool actions = prompt.target == Target::kActions;
    OutputGrammar grammar(2, actions ? 3 : 2);
    const int max_new = grammar.MaxBytes() + 1;
    Encoder enc{&tok, &mc, prompt.image};
    std::vector<Encoded> prompts;
    for (size_t i = 0; i < ex.size(); ++i) {
      ASSIGN_OR_RETURN(Encoded e, enc.Prompt(ex[i], max_new));
      e.example = static_cast<int>(i);
      prompts.push_back(std::move(e));
    }
    sum.truncated_prompts = enc.truncated;
    if (enc.truncated > 0) {
      log::Warn("{} of {} prompts were longer than the context of {} tokens (with {} reserved for the answer): their reasoning was truncated",
                enc.truncated, ex.size(), mc.context, max_new);
    }
    const torch::Tensor ego_all = EgoFeatures(ex, prompt.command);
    const int K = o.k;
    const int S = o.samples > 0 ? o.samples : K;  // decoded rows per clip
    if (o.samples > 0) {
      if (o.select == Selection::kRisk) {
        log::Info("{} samples per clip; candidate 0 is their median, 1..{} chosen from the cluster means and the "
                  "samples to lower the at-time error the samples expect{}", S, K - 1,
                  actions ? "" : ", their first 3 s the geometric median of the samples that pick them");
      } else {
        log::Info("{} samples per clip; candidate 0 is their median, 1..{} the means of {} clusters of them", S, K - 1, K - 1);
      }
    }
    Progress progress("driver-sft predict", static_cast<int64_t>(ex.size()), "clips");
    int64_t generated = 0;
    for (size_t b0 = 0; b0 < prompts.size(); b0 += static_cast<size_t>(o.batch_size)) {
      const size_t b1 = std::min(prompts.size(), b0 + static_cast<size_t>(o.batch_size));
      std::vector<const Encoded*> rows;
      for (size_t i = b0; i < b1; ++i) rows.push_back(&prompts[i]);
      std::vector<torch::Tensor> imgs;
      if (prompt.image) {
        for (size_t i = b0; i < b1; ++i) {
          auto t = LoadImage(ex[i].image_path, mc);
          if (!t.ok()) return t.status().WithContext("token " + ex[i].token);
          imgs.push_back(std::move(t).value());
        }
      }
      // indices into imgs are batch-local
      std::vector<Encoded> local(rows.size());
      std::vector<const Encoded*> lrows;
      for (size_t i = 0; i < rows.size(); ++i) local[i] = *rows[i], local[i].example = static_cast<int>(i), lrows.push_back(&local[i]);
      const torch::Tensor ego = ego_all.slice(0, static_cast<int64_t>(b0), static_cast<int64_t>(b1));
      Batch b = MakeBatch(lrows, PrefixInputs{prompt.image ? &imgs : nullptr, mc.ego_tokens > 0 ? &ego : nullptr}, false);
      ToDevice(&b, device);
      const int64_t Bc = static_cast<int64_t>(rows.size()), R = Bc * S, T = b.ids.size(1);
      std::vector<LayerCache> cache(static_cast<size_t>(mc.n_layers));
      for (auto& c : cache) c.capacity = T + max_new;
      auto h = model->Hidden(b.ids, b.pos, b.valid, b.prefix, &cache);
      auto logits = model->Logits(h.select(1, T - 1)).repeat_interleave(S, 0);  // [R, V]
      for (auto& c : cache) c.k = c.k.repeat_interleave(S, 0), c.v = c.v.repeat_interleave(S, 0);
      auto valid = b.valid.repeat_interleave(S, 0);
      std::vector<int64_t> next_pos(R);
      std::vector<Candidate> cands(R);
      for (int64_t r = 0; r < R; ++r) {
        const int64_t ci = r / S;
        const int k = static_cast<int>(r % S);
        next_pos[r] = static_cast<int64_t>(rows[ci]->ids.size());
        cands[r].greedy = o.samples == 0 && o.greedy_first && k == 0;
        cands[r].rng.seed(SeedFor(o.seed, ex[b0 + ci].token, k));
        cands[r].state = grammar.Start();
      }
      const int V = tok.vocab_size();
      for (int step = 0; step < max_new; ++step) {
        auto lcpu = logits.to(torch::kCPU).to(torch::kFloat32).contiguous();
        const float* L = lcpu.data_ptr<float>();
        std::vector<int64_t> next(R, Tokenizer::kEos);
        bool all_done = true;
        for (int64_t r = 0; r < R; ++r) {
          Candidate& c = cands[r];
          if (c.done) continue;
          const std::vector<int>* allowed = o.constrained ? &grammar.TokenTransitions(c.state, tok) : nullptr;
          double lp = 0;
          const int t = PickToken(L + r * V, V, allowed, &c, o.temperature, o.top_p, &lp);
          c.logprob += lp;
          ++generated;
          if (t == Tokenizer::kEos) {
            c.done = true;
          } else {
            c.ids.push_back(t);
            if (o.constrained) c.state = (*allowed)[t];
            next[r] = t;
            all_done = false;
          }
        }
        if (all_done || step + 1 == max_new) break;
        auto ids = torch::from_blob(next.data(), {R, 1}, torch::kLong).clone().to(device);
        auto pos = torch::from_blob(next_pos.data(), {R, 1}, torch::kLong).clone().to(device);
        valid = torch::cat({valid, torch::ones({R, 1}, torch::TensorOptions().dtype(torch::kBool).device(device))}, 1);
        auto hs = model->Hidden(ids, pos, valid, Prefix{}, &cache);
        logits = model->Logits(hs.select(1, 0));
        for (auto& p : next_pos) ++p;
      }
      // Per clip: the candidates' texts, log-probs and parsed pairs (model output space), then written.
      std::vector<std::vector<std::string>> texts(Bc);
      std::vector<std::vector<double>> logprobs(Bc);
      std::vector<std::vector<Pairs>> parsed(Bc);
      std::vector<int32_t> failures(Bc, 0);
      for (int64_t ci = 0; ci < Bc; ++ci) {
        for (int k = 0; k < S; ++k) {
          const Candidate& c = cands[ci * S + k];
          std::string text = tok.Decode(c.ids);
          auto pairs = ParsePairs(text, 2, actions ? 3 : 2);
          if (pairs && c.done) {
            parsed[ci].push_back(*pairs);
          } else {
            ++failures[ci];  // counted; with --samples it drops out of the consensus
          }
          if (o.samples == 0) texts[ci].push_back(std::move(text)), logprobs[ci].push_back(c.logprob);
        }
      }
      if (o.samples > 0) {
        // consensus candidates, written back as text with the target's decimals (the stored
        // values are the text's), scored under the model by teacher forcing
        std::vector<Encoded> scored;
        std::vector<int64_t> owner;
        for (int64_t ci = 0; ci < Bc; ++ci) {
          std::vector<Pairs> cons;
          if (o.select == Selection::kClusters) {
            cons = ConsensusCandidates(parsed[ci], K);
          } else if (actions) {
            const double speed = ex[b0 + ci].speed_mps;
            cons = RiskCandidates(parsed[ci], K, [speed](const Pairs& a) { return ActionsToWaypoints(a, speed); });
          } else {
            cons = RiskCandidates(parsed[ci], K);
          }
          parsed[ci].clear();
          for (const Pairs& c : cons) {
            std::string text;
            if (actions) {
              text = FormatActionTarget(c.data());
            } else {
              double wp[3 * kNumFuture] = {};
              for (int i = 0; i < kNumFuture; ++i) wp[3 * i] = c[2 * i], wp[3 * i + 1] = c[2 * i + 1];
              text = FormatWaypointTarget(wp);
            }
            auto back = ParsePairs(text, 2, actions ? 3 : 2);
            if (!back) return Status::Internal("token {}: consensus candidate '{}' does not parse", ex[b0 + ci].token, text);
            parsed[ci].push_back(*back);
            Encoded sc = local[ci];
            std::vector<int> target = tok.Encode(text);
            sc.ids.insert(sc.ids.end(), target.begin(), target.end());
            sc.ids.push_back(Tokenizer::kEos);
            scored.push_back(std::move(sc));
            owner.push_back(ci);
            texts[ci].push_back(std::move(text));
          }
        }
        if (!scored.empty()) {
          std::vector<const Encoded*> srows;
          for (const Encoded& e : scored) srows.push_back(&e);
          Batch sb = MakeBatch(srows, PrefixInputs{prompt.image ? &imgs : nullptr, mc.ego_tokens > 0 ? &ego : nullptr}, true);
          ToDevice(&sb, device);
          const std::vector<double> lp = RowLogprobs(model, sb);
          for (size_t i = 0; i < lp.size(); ++i) logprobs[owner[i]].push_back(lp[i]);
        }
      }
      for (int64_t ci = 0; ci < Bc; ++ci) {
        const Example& e = ex[b0 + ci];
        RETURN_IF_ERROR(out_token.Append(e.token));
        out_wp.Append();
        out_text.Append();
        out_lp.Append();
        for (size_t k = 0; k < texts[ci].size(); ++k) {
          RETURN_IF_ERROR(out_text_item.Append(texts[ci][k]));
          out_lp_item.Append(logprobs[ci][k]);
        }
        for (const Pairs& pairs : parsed[ci]) {
          const Pairs xy = actions ? ActionsToWaypoints(pairs, e.speed_mps) : pairs;
          out_cand.AppendValues(xy.data());
          ++sum.candidates;
        }
        out_fail.Append(failures[ci]);
        sum.parse_failures += failures[ci];
        RETURN_IF_ERROR(writer->EndRows());
        ++sum.rows;
      }
      progress.Add(Bc);
    }
    progress.Finish();
    sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    sum.tokens_per_s = generated / std::max(1e-9, sum.seconds);
  }
  RETURN_IF_ERROR(writer->Finish());
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  sum.trajectories_per_s = sum.candidates / std::max(1e-9, sum.seconds);
  log::Info("predicted {} clips, {} candidates in {:.1f} s ({:.1f} trajectories/s); {} parse failures; wrote {}",
            sum.rows, sum.candidates, sum.seconds, sum.trajectories_per_s, sum.parse_failures, o.out_path);
  return sum;
}

Result<double> MeasureMatmulGflops(int n, int reps, int threads) {
  if (n < 16 || reps < 1) return Status::InvalidArgument("need n >= 16 and reps >= 1");
  if (threads > 0) torch::set_num_threads(threads);
  torch::manual_seed(0);
  auto a = torch::randn({n, n}), b = torch::randn({n, n}), c = torch::empty({n, n});
  torch::matmul_out(c, a, b);
  double best = 1e30;
  for (int i = 0; i < reps; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    torch::matmul_out(c, a, b);
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  return 2.0 * n * n * static_cast<double>(n) / best / 1e9;
}

Result<double> BenchmarkTrainStep(const ModelConfig& mc, int batch, int seq_len, int target_len, int steps,
                                  int threads) {
  KeepLargeAllocationsInTheHeap();
  std::string why;
  if (!mc.Check(&why)) return Status::InvalidArgument("{}", why);
  if (seq_len > mc.context || target_len >= seq_len || steps < 1) {
    return Status::InvalidArgument("need target_len < seq_len <= context and steps >= 1");
  }
  if (threads > 0) torch::set_num_threads(threads);
  torch::manual_seed(0);
  DriverLM model(mc);
  TrainOptions o;
  auto opt = MakeOptimizer(*model, o);
  std::mt19937_64 rng(0);
  std::vector<Encoded> rows(batch);
  std::vector<const Encoded*> ptrs;
  for (auto& r : rows) {
    for (int j = 0; j < seq_len; ++j) r.ids.push_back(Tokenizer::kNumSpecial + static_cast<int>(rng() % (mc.vocab_size - Tokenizer::kNumSpecial)));
    r.target_begin = seq_len - target_len;
    ptrs.push_back(&r);
  }
  Batch b = MakeBatch(ptrs, PrefixInputs{}, true);
  auto step = [&]() {
    opt->zero_grad();
    (SumNll(model, b) / static_cast<double>(b.target_tokens)).backward();
    torch::nn::utils::clip_grad_norm_(model->parameters(), 1.0);
    opt->step();
  };
  step();
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < steps; ++i) step();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return static_cast<double>(steps) * batch * seq_len / s;
}

}  // namespace navidrive::driver
