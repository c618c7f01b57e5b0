// Training of the Driver LM: the tokenizer (trained on the corpus, the saved one on --resume, or
// --init's), config.json, the encoded examples and their prefix inputs, then epochs of
// gradient-accumulated AdamW steps with a validation loss and a checkpoint per epoch.
#include <algorithm>
#include <chrono>
#include <limits>
#include <cmath>
#include <filesystem>
#include <numeric>

#include <fmt/ranges.h>

#include "driver/train/lm_train.h"

#include "clip/row_shards.h"
#include "driver/model/model_dir.h"
#include "driver/model/runtime.h"
#include "driver/train/metrics_log.h"
#include "util/file.h"
#include "util/hash.h"
#include "util/logging.h"
#include "util/progress.h"
#include "util/rng.h"
#include "driver/kernels/cpu_gemm.h"
#include "driver/model/batch.h"
#include "driver/model/checkpoint.h"
#include "driver/train/collective_ops.h"
#include "driver/model/ego_norm.h"
#include "driver/model/lm_loss.h"
#include "driver/train/schedule.h"

namespace navidrive::driver {

namespace fs = std::filesystem;

namespace {

// The training prompts and targets, and --tokenizer-reasons' texts.
Result<std::vector<std::string>> TokenizerCorpus(const std::vector<Example>& train, const std::string& extra_reasons) {
  std::vector<std::string> corpus;
  if (!extra_reasons.empty()) {
    if (!fs::exists(extra_reasons)) return Status::NotFound("--tokenizer-reasons: {} does not exist", extra_reasons);
    NAVI_ASSIGN_OR_RETURN(const clip::ReasonRows rows, clip::ReadReasons(extra_reasons));
    int64_t n = 0;
    for (const auto& t : rows.text.values) {
      if (t && !t->empty()) corpus.push_back(*t), ++n;
    }
    log::Info("the tokenizer also learns from {} reasoning texts of {}", n, extra_reasons);
  }
  for (const Example& e : train) {
    corpus.push_back(e.system);
    if (!e.reasoning.empty()) corpus.push_back(e.reasoning);
    corpus.push_back(e.user);
    corpus.push_back(e.target);
  }
  return corpus;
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

// With --device cuda, each rank of a node takes its own GPU.
torch::Device TrainDevice(const TrainOptions& o) {
  if (o.device == Device::kCuda && o.dist.enabled()) return torch::Device(torch::kCUDA, o.dist.local_rank);
  return TorchDevice(o.device);
}

// The fast step's linear-layer products for --precision (the reference step and a GPU: float).
Result<Products> FastProducts(const TrainOptions& o) {
  if (o.step != TrainStep::kFast || o.device != Device::kCpu || o.precision == TrainPrecision::kFloat) {
    return Products::kFloat;
  }
  if (o.precision == TrainPrecision::kAuto) {
    return CpuHasNativeBf16() && HaveCpuGemmBf16() ? Products::kBf16 : Products::kFloat;
  }
  if (!HaveCpuGemmBf16()) {
    return Status::Unimplemented("--precision bf16: this process's libdnnl has no bfloat16 product "
                                 "(dnnl_gemm_bf16bf16f32); use --precision fp32 or auto");
  }
  if (!CpuHasNativeBf16()) log::Warn("--precision bf16 on a CPU without AVX-512 BF16: it may run no faster than fp32");
  return Products::kBf16;
}

// This process's peak resident memory so far, in whole MB.
double PeakRssMb() { return std::round(static_cast<double>(PeakResidentBytes()) / (1 << 20)); }

int64_t TokenCount(const std::vector<Encoded>& rows) {
  int64_t n = 0;
  for (const Encoded& e : rows) n += static_cast<int64_t>(e.ids.size());
  return n;
}

class LmTraining {
 public:
  LmTraining(const TrainOptions& o, const TrainingSet& data, Collective& ranks)
      : o_(o), data_(data), ranks_(ranks), device_(TrainDevice(o)), mc_(o.model), model_(nullptr) {}

  Status Prepare() {
    NAVI_RETURN_IF_ERROR(PrepareTokenizer());
    NAVI_RETURN_IF_ERROR(SizeContext());
    NAVI_RETURN_IF_ERROR(WriteConfig());
    NAVI_RETURN_IF_ERROR(EncodeExamples());
    NAVI_RETURN_IF_ERROR(LoadPrefixInputs());
    NAVI_RETURN_IF_ERROR(BuildModel());
    PlanSteps();
    NAVI_RETURN_IF_ERROR(Resume());
    // the ranks start from one set of weights (they drew the same; this makes sure)
    return BroadcastModule(ranks_, *model_);
  }

  Result<TrainSummary> Run() {
    const auto t0 = std::chrono::steady_clock::now();
    for (int epoch = start_epoch_; epoch < o_.epochs && !stop_; ++epoch) {
      NAVI_RETURN_IF_ERROR(Epoch(epoch));
      ReleaseFreeHeapPages();
    }
    sum_.steps = step_;
    sum_.tokens = tokens_;
    sum_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    sum_.tokens_per_s = tokens_ / std::max(1e-9, sum_.seconds);
    sum_.gradient_sum_seconds = GradientSumSeconds(ranks_);
    NAVI_ASSIGN_OR_RETURN(sum_.peak_rss_mb, PeakRssPerRank());
    if (!ranks_.root()) return sum_;
    NAVI_RETURN_IF_ERROR(SaveCheckpoint((fs::path(o_.out_dir) / "model.pt").string(), *model_, fingerprint_, nullptr,
                                   o_.epochs, step_));
    log::Info("trained {} steps, {} tokens in {:.1f} s ({:.0f} tokens/s); peak RSS {} MB; model in {}", step_, tokens_,
              sum_.seconds, sum_.tokens_per_s, fmt::join(sum_.peak_rss_mb, " / "), o_.out_dir);
    return sum_;
  }

 private:
  // Each rank's peak resident memory so far (MB, whole), gathered to every rank.
  Result<std::vector<double>> PeakRssPerRank() {
    auto peaks = torch::zeros({ranks_.world_size()}, torch::kFloat64);
    peaks[ranks_.rank()] = PeakRssMb();
    if (ranks_.enabled()) NAVI_RETURN_IF_ERROR(SumOverRanks(ranks_, peaks));
    peaks = peaks.contiguous();
    return std::vector<double>(peaks.data_ptr<double>(), peaks.data_ptr<double>() + peaks.numel());
  }

  std::string OutPath(const std::string& name) const { return (fs::path(o_.out_dir) / name).string(); }
  fs::path CheckpointDir() const { return fs::path(o_.out_dir) / "checkpoints"; }

  // --init's tokenizer and model config (its weights come in BuildModel).
  Status InitFromModelDir() {
    auto init = ReadModelDir(o_.init_dir);
    if (!init.ok()) return init.status().WithContext("--init");
    mc_ = init->model;
    mc_.max_step_m = o_.model.max_step_m;  // the decode's bound is this run's, not --init's
    init_config_ = init->config_json;
    if (mc_.kind != ModelKind::kLm) {
      return Status::InvalidArgument("--init {}: not a Driver LM (kind {})", o_.init_dir, ModelKindName(mc_.kind));
    }
    if (data_.prompt.image != mc_.image) {
      return Status::InvalidArgument("--init {}: the model was trained {} the image encoder; --image must match",
                                     o_.init_dir, mc_.image ? "with" : "without");
    }
    auto init_tok = LoadTokenizer(*init);
    if (!init_tok.ok()) return init_tok.status().WithContext("--init");
    tok_ = std::move(init_tok).value();
    // saved as this version writes it: config.json hashes these bytes
    return ranks_.root() ? tok_.Save(OutPath("tokenizer.json")) : Status::Ok();
  }

  // Trained on the training corpus (deterministic), the saved one on --resume, or --init's.
  Status PrepareTokenizer() {
    const std::string tok_path = OutPath("tokenizer.json");
    if (!o_.init_dir.empty()) {
      NAVI_RETURN_IF_ERROR(InitFromModelDir());
    } else if (o_.resume && fs::exists(tok_path)) {
      NAVI_ASSIGN_OR_RETURN(tok_, Tokenizer::Load(tok_path));
    } else {
      // every rank trains the same one (deterministic); rank 0 saves it
      NAVI_ASSIGN_OR_RETURN(const auto corpus, TokenizerCorpus(data_.train, o_.tokenizer_reasons));
      NAVI_ASSIGN_OR_RETURN(tok_, Tokenizer::Train(corpus, mc_.vocab_size, mc_.numbers));
      if (ranks_.root()) NAVI_RETURN_IF_ERROR(tok_.Save(tok_path));
    }
    mc_.vocab_size = tok_.vocab_size();
    return Status::Ok();
  }

  // A prompt with reasoning is never cut: the context grows to the longest example (rounded up to
  // 64 tokens) unless it is fixed (--context, or --init's model), where an example that does not
  // fit is an error naming it. A --resume sizes it as its first run did (the same data).
  Status SizeContext() {
    if (!data_.prompt.reason) return Status::Ok();
    ModelConfig unbounded = mc_;
    unbounded.context = std::numeric_limits<int>::max() / 2;
    PromptEncoder probe(tok_, unbounded, data_.prompt.image);
    // Uncut, these are the encodings EncodeExamples would make once the context holds them all.
    NAVI_ASSIGN_OR_RETURN(train_enc_, probe.FullAll(data_.train));
    NAVI_ASSIGN_OR_RETURN(val_enc_, probe.FullAll(data_.val));
    encoded_ = true;
    int64_t longest = 0;
    std::string token;
    for (const auto& [set, examples] : {std::pair{&train_enc_, &data_.train}, std::pair{&val_enc_, &data_.val}}) {
      for (const Encoded& enc : *set) {
        if (static_cast<int64_t>(enc.ids.size()) > longest) {
          longest = static_cast<int64_t>(enc.ids.size()), token = (*examples)[enc.example].token;
        }
      }
    }
    if (longest <= mc_.context) return Status::Ok();
    if (o_.context_given || !o_.init_dir.empty()) {
      return Status::InvalidArgument(
          "token {}: its example is {} tokens with the reasoning, over the context of {} ({}): its reasoning would "
          "be cut; {}",
          token, longest, mc_.context, o_.context_given ? "--context" : "--init's model",
          o_.context_given ? fmt::format("give --context {} or more, or leave it out to size it from the data", longest)
                           : "fine-tune from a model with a longer context");
    }
    const int sized = static_cast<int>((longest + 63) / 64 * 64);
    log::Info("context: {} tokens (the preset's {}), to hold the longest example whole (token {}, {} tokens)", sized,
              mc_.context, token, longest);
    mc_.context = sized;
    return Status::Ok();
  }

  // config.json; on --resume its weights' part (Fingerprint: all but the decode options) must
  // be the one the checkpoints were written under. The decode bound is this run's: a model
  // trained before there was one, or with another, resumes and gets it.
  Status WriteConfig() {
    const std::string cfg_path = OutPath("config.json");
    const std::string cfg = ConfigJson(mc_, data_.prompt, HashBytes(tok_.ToJson()));
    if (o_.resume && fs::exists(cfg_path)) {
      NAVI_ASSIGN_OR_RETURN(const std::string old, ReadFileToString(cfg_path));
      if (Fingerprint(old) != Fingerprint(cfg)) {
        return Status::InvalidArgument("--resume: {} was written with other model or prompt options than these",
                                       cfg_path);
      }
      if (old != cfg) log::Info("--resume: {}: the decode options are this run's (--max-step-m {})", cfg_path, mc_.max_step_m);
    }
    // the tokenizer each rank trained or read is in it
    NAVI_RETURN_IF_ERROR(ranks_.Agree("config.json", HashBytes(cfg)));
    if (ranks_.root()) NAVI_RETURN_IF_ERROR(WriteFileAtomic(cfg_path, cfg));
    fingerprint_ = Fingerprint(cfg);
    return Status::Ok();
  }

  Status EncodeExamples() {
    if (encoded_) {  // by SizeContext, with nothing cut
      ReportLengths();
      return Status::Ok();
    }
    PromptEncoder enc(tok_, mc_, data_.prompt.image);
    NAVI_ASSIGN_OR_RETURN(train_enc_, enc.FullAll(data_.train));
    sum_.truncated_prompts = enc.truncated();
    NAVI_ASSIGN_OR_RETURN(val_enc_, enc.FullAll(data_.val));
    if (enc.truncated() > 0) {
      log::Warn("{} of {} prompts were longer than the context of {} tokens: their reasoning was truncated",
                enc.truncated(), data_.train.size() + data_.val.size(), mc_.context);
    }
    ReportLengths();
    return Status::Ok();
  }

  // The longest sequence against the context, and the reasoning's share of the prompts.
  void ReportLengths() {
    for (const auto* set : {&train_enc_, &val_enc_}) {
      for (const Encoded& e : *set) sum_.longest_sequence = std::max<int64_t>(sum_.longest_sequence, e.ids.size());
    }
    int64_t texts = 0, tokens = 0;
    for (const Example& e : data_.train) {
      if (e.reasoning.empty()) continue;
      ++texts;
      tokens += static_cast<int64_t>(tok_.Encode(e.reasoning).size());
    }
    sum_.reasoning_tokens = texts > 0 ? static_cast<double>(tokens) / texts : 0.0;
    const std::string reasoning =
        texts > 0 ? fmt::format("; reasoning {:.1f} tokens per text ({} texts)", sum_.reasoning_tokens, texts) : "";
    log::Info("longest sequence {} tokens of the context's {}{}", sum_.longest_sequence, mc_.context, reasoning);
  }

  Status LoadPrefixInputs() {
    const PromptOptions& prompt = data_.prompt;
    if (prompt.image) {
      NAVI_ASSIGN_OR_RETURN(train_img_, LoadImages(data_.train, mc_));
      NAVI_ASSIGN_OR_RETURN(val_img_, LoadImages(data_.val, mc_));
    }
    train_ego_ = EgoFeatures(data_.train, prompt.command);
    val_ego_ = EgoFeatures(data_.val, prompt.command);
    train_in_ = {prompt.image ? &train_img_ : nullptr, mc_.ego_tokens > 0 ? &train_ego_ : nullptr};
    val_in_ = {prompt.image ? &val_img_ : nullptr, mc_.ego_tokens > 0 ? &val_ego_ : nullptr};
    return Status::Ok();
  }

  // Seeded initialization (or --init's weights), on the device, and the optimizer.
  Status BuildModel() {
    torch::manual_seed(o_.seed);
    model_ = DriverLM(mc_);
    // the training set's statistics (a --resume replaces them with the checkpoint's, the same)
    if (mc_.ego_tokens > 0) SetEgoNormalization(train_ego_, model_->ego_encoder->in_mean, model_->ego_encoder->in_std);
    if (!o_.init_dir.empty()) {
      // weights and the ego normalization the init model was trained with
      NAVI_RETURN_IF_ERROR(LoadWeights((fs::path(o_.init_dir) / "model.pt").string(), *model_, Fingerprint(init_config_))
                          .WithContext("--init"));
      log::Info("initialized from {}", o_.init_dir);
    }
    model_->to(device_);
    model_->fast_step = o_.step == TrainStep::kFast;
    NAVI_ASSIGN_OR_RETURN(model_->products, FastProducts(o_));
    sum_.precision = model_->products == Products::kBf16 ? "bf16" : "fp32";
    log::Info("training step: {}, {} linear-layer products", TrainStepName(o_.step), sum_.precision);
    opt_ = MakeOptimizer(*model_, o_);
    sum_.parameters = CountParameters(*model_);
    sum_.examples = static_cast<int64_t>(data_.train.size());
    return Status::Ok();
  }

  void PlanSteps() {
    n_ = static_cast<int64_t>(train_enc_.size());
    micro_per_epoch_ = (n_ + o_.batch_size - 1) / o_.batch_size;
    steps_per_epoch_ = (micro_per_epoch_ + o_.grad_accum - 1) / o_.grad_accum;
    total_steps_ = steps_per_epoch_ * o_.epochs;
    log::Info(
        "Driver LM {}: {} parameters, vocab {}, {} layers x {}, context {}; mean sequence {} tokens; {} steps of {} x {} "
        "sequences",
        PresetName(mc_.preset), sum_.parameters, mc_.vocab_size, mc_.n_layers, mc_.d_model, mc_.context,
        TokenCount(train_enc_) / std::max<int64_t>(1, n_), total_steps_, o_.grad_accum, o_.batch_size);
  }

  // --resume: the last epoch checkpoint in --out, and the metrics rows up to it.
  Status Resume() {
    if (ranks_.root()) fs::create_directories(CheckpointDir());
    if (!o_.resume) return Status::Ok();
    for (int e = o_.epochs; e >= 1; --e) {
      const std::string p = (CheckpointDir() / fmt::format("epoch-{}.pt", e)).string();
      if (!fs::exists(p)) continue;
      int ep = 0;
      NAVI_RETURN_IF_ERROR(LoadCheckpoint(p, *model_, fingerprint_, opt_.get(), &ep, &step_));
      start_epoch_ = ep;
      metrics_.KeepEarlierRows(OutPath("metrics.csv"), ep);
      log::Info("resumed from {} (epoch {}, step {})", p, ep, step_);
      break;
    }
    if (start_epoch_ == 0) log::Warn("--resume: no checkpoint in {}; starting from scratch", CheckpointDir().string());
    sum_.start_epoch = start_epoch_;
    // every rank reads --out (shared storage): they must have found the same checkpoint
    return ranks_.Agree("resumed epoch and step", fmt::format("{} {}", start_epoch_, step_));
  }

  // Mean NLL per target token over `data`, in batches of 8 (the ranks take every world-th).
  Result<double> EvalLoss(const std::vector<Encoded>& data, const PrefixInputs& inputs) {
    torch::NoGradGuard g;
    model_->eval();
    double nll = 0;
    int64_t count = 0;
    const size_t world = static_cast<size_t>(ranks_.world_size());
    for (size_t i = 8 * static_cast<size_t>(ranks_.rank()); i < data.size(); i += 8 * world) {
      Batch b = MakeBatch(RowPointers(data, i, i + 8), inputs, true);
      ToDevice(&b, device_);
      nll += SumNll(model_, b).item<double>();
      count += b.target_tokens;
    }
    model_->train();
    if (ranks_.enabled()) {
      auto totals = torch::tensor({nll, static_cast<double>(count)}, torch::kFloat64);
      NAVI_RETURN_IF_ERROR(SumOverRanks(ranks_, totals));
      nll = totals[0].item<double>(), count = static_cast<int64_t>(totals[1].item<double>());
    }
    return nll / std::max<int64_t>(1, count);
  }

  // This rank's micro-batches of optimizer step s of an epoch, in `perm` order: its contiguous
  // share of the step's grad_accum x batch_size sequences, cut into batch_size; one process
  // takes them all. *targets: the target tokens of the whole step, every rank's.
  std::vector<std::vector<const Encoded*>> MicroBatches(const std::vector<int64_t>& perm, int64_t s,
                                                        int64_t* targets) const {
    const int64_t step_rows = static_cast<int64_t>(o_.grad_accum) * o_.batch_size;
    const int64_t begin = s * step_rows, end = std::min(n_, begin + step_rows);
    *targets = 0;
    for (int64_t i = begin; i < end; ++i) {
      const Encoded& e = train_enc_[perm[i]];
      *targets += static_cast<int64_t>(e.ids.size()) - e.target_begin;
    }
    const int64_t world = ranks_.world_size(), rank = ranks_.rank();
    const int64_t mine_begin = begin + (end - begin) * rank / world, mine_end = begin + (end - begin) * (rank + 1) / world;
    std::vector<std::vector<const Encoded*>> micro;
    for (int64_t i = mine_begin; i < mine_end; i += o_.batch_size) {
      std::vector<const Encoded*> rows;
      for (int64_t j = i; j < std::min(mine_end, i + o_.batch_size); ++j) rows.push_back(&train_enc_[perm[j]]);
      micro.push_back(std::move(rows));
    }
    return micro;
  }

  struct StepTotals {
    double nll = 0;
    int64_t targets = 0;
  };

  // The ranks' gradients, NLL and tokens of a step summed (the logged loss is the global mean).
  Status SumStep(double* nll, int64_t* tokens) {
    if (!ranks_.enabled()) return Status::Ok();
    NAVI_RETURN_IF_ERROR(SumGradients(ranks_, model_->parameters()));
    auto totals = torch::tensor({*nll, static_cast<double>(*tokens)}, torch::kFloat64);
    NAVI_RETURN_IF_ERROR(SumOverRanks(ranks_, totals));
    *nll = totals[0].item<double>(), *tokens = static_cast<int64_t>(totals[1].item<double>());
    return Status::Ok();
  }

  // One optimizer step (its micro-batches' gradients accumulated), its metrics row.
  Result<StepTotals> Step(int epoch, const std::vector<int64_t>& perm, int64_t s, Progress* progress) {
    StepTotals st;
    const auto micro = MicroBatches(perm, s, &st.targets);
    const auto ts = std::chrono::steady_clock::now();
    opt_->zero_grad();
    int64_t step_tokens = 0;
    for (size_t m = 0; m < micro.size(); ++m) {
      Batch b = MakeBatch(micro[m], train_in_, true);
      ToDevice(&b, device_);
      auto nll = SumNll(model_, b);
      const double v = nll.item<double>();
      NAVI_RETURN_IF_ERROR(CheckedLoss(v, epoch, step_, s * o_.grad_accum + static_cast<int64_t>(m), micro[m], data_.train));
      (nll / static_cast<double>(st.targets)).backward();
      st.nll += v;
      step_tokens += b.tokens;
    }
    NAVI_RETURN_IF_ERROR(SumStep(&st.nll, &step_tokens));
    progress->Add(step_tokens);
    const double gnorm = torch::nn::utils::clip_grad_norm_(model_->parameters(), o_.clip_norm);
    if (!std::isfinite(gnorm)) {
      return Status::Internal("non-finite gradient norm at epoch {}, optimizer step {}; stopping", epoch + 1, step_);
    }
    const double lr = LrAt(o_, step_, total_steps_);
    SetLr(*opt_, lr);
    opt_->step();
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
    const double loss = st.nll / static_cast<double>(st.targets);
    sum_.step_losses.push_back(loss);
    metrics_.AddTrain(epoch + 1, step_, lr, loss, st.targets, step_tokens / std::max(1e-9, secs));
    tokens_ += step_tokens;
    ++step_;
    return st;
  }

  Status Epoch(int epoch) {
    std::vector<int64_t> perm(n_);
    std::iota(perm.begin(), perm.end(), 0);
    Rng rng(Rng::Mix(o_.seed * 1000003ULL + static_cast<uint64_t>(epoch)));
    rng.Shuffle(std::span<int64_t>(perm));
    Progress progress(fmt::format("driver-sft epoch {}/{}", epoch + 1, o_.epochs), TokenCount(train_enc_), "tokens");
    StepTotals epoch_totals;
    for (int64_t s = 0; s < steps_per_epoch_ && !stop_; ++s) {
      NAVI_ASSIGN_OR_RETURN(const StepTotals st, Step(epoch, perm, s, &progress));
      epoch_totals.nll += st.nll;
      epoch_totals.targets += st.targets;
      stop_ = o_.max_steps > 0 && step_ >= o_.max_steps;
    }
    progress.Finish();
    return EndEpoch(epoch, epoch_totals);
  }

  // Validation, the epoch's log line, metrics and checkpoint.
  Status EndEpoch(int epoch, const StepTotals& totals) {
    std::string val_text;
    if (!val_enc_.empty()) {
      NAVI_ASSIGN_OR_RETURN(const double vl, EvalLoss(val_enc_, val_in_));
      sum_.val_losses.push_back(vl);
      metrics_.AddVal(epoch + 1, step_, vl);
      val_text = fmt::format(", validation loss {:.4f}", vl);
    }
    log::Info("epoch {}/{}: train loss {:.4f}{}; peak RSS {} MB", epoch + 1, o_.epochs,
              totals.nll / std::max<int64_t>(1, totals.targets), val_text, PeakRssMb());
    if (!ranks_.root()) return Status::Ok();
    NAVI_RETURN_IF_ERROR(metrics_.Write(o_.out_dir));
    if (stop_) return Status::Ok();
    return SaveCheckpoint((CheckpointDir() / fmt::format("epoch-{}.pt", epoch + 1)).string(), *model_, fingerprint_,
                          opt_.get(), epoch + 1, step_);
  }

  const TrainOptions& o_;
  const TrainingSet& data_;
  Collective& ranks_;
  const torch::Device device_;
  Tokenizer tok_;
  ModelConfig mc_;
  std::string init_config_, fingerprint_;
  std::vector<Encoded> train_enc_, val_enc_;
  bool encoded_ = false;  // train_enc_ and val_enc_ made by SizeContext
  std::vector<torch::Tensor> train_img_, val_img_;
  torch::Tensor train_ego_, val_ego_;
  PrefixInputs train_in_, val_in_;
  DriverLM model_;
  std::unique_ptr<torch::optim::AdamW> opt_;
  int64_t n_ = 0, micro_per_epoch_ = 0, steps_per_epoch_ = 0, total_steps_ = 0;
  int start_epoch_ = 0;
  int64_t step_ = 0, tokens_ = 0;
  bool stop_ = false;
  MetricsLog metrics_;
  TrainSummary sum_;
};

}  // namespace

Result<TrainSummary> TrainLm(const TrainOptions& o, const TrainingSet& data, Collective& ranks) {
  LmTraining training(o, data, ranks);
  NAVI_RETURN_IF_ERROR(training.Prepare());
  return training.Run();
}

}  // namespace navidrive::driver
