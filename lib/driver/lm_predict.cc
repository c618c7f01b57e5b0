// Prediction with the Driver LM: the prompts encoded with room for the longest answer, then per
// batch of clips the KV-cached sampler's rows (sampler.h), parsed; with --samples, the consensus
// candidates written back as text and scored under the model by teacher forcing.
#include <algorithm>

#include "driver/internal/candidates.h"
#include "driver/internal/lanes.h"
#include "driver/internal/lm.h"
#include "util/logging.h"
#include "util/progress.h"
// after the navidrive headers (see internal/model.h)
#include "driver/internal/batch.h"
#include "driver/internal/checkpoint.h"
#include "driver/internal/lm_loss.h"
#include "driver/internal/sampler.h"

namespace navidrive::driver {

namespace {

// One decoding batch: the clips' prompts (Encoded::example batch-local) and prefix inputs.
struct ClipBatch {
  size_t begin = 0;  // first clip
  std::vector<Encoded> prompts;
  std::vector<torch::Tensor> images;
  torch::Tensor ego;
  PrefixInputs Inputs(bool image, bool ego_slots) const { return {image ? &images : nullptr, ego_slots ? &ego : nullptr}; }
};

// What one decoding lane (lanes.h) owns: the tokenizer's and the grammar's caches fill as they
// are used, so every lane has its own; the model is shared, read only.
struct Lane {
  Lane(const Tokenizer& t, Target target) : tok(t), grammar(2, target == Target::kActions ? 3 : 2) {}
  Tokenizer tok;
  OutputGrammar grammar;
  std::unique_ptr<Sampler> sampler;
};

class LmPredictor {
 public:
  LmPredictor(const PredictOptions& o, const ModelDir& saved, const std::vector<Example>& ex)
      : o_(o), saved_(saved), ex_(ex), mc_(saved.model), device_(TorchDevice(o.device)), model_(nullptr) {}

  Status Prepare(PredictSummary* sum) {
    ASSIGN_OR_RETURN(tok_, LoadTokenizer(saved_));
    mc_.vocab_size = tok_.vocab_size();
    model_ = DriverLM(mc_);
    RETURN_IF_ERROR(LoadWeights(saved_.WeightsPath(), *model_, Fingerprint(saved_.config_json)));
    model_->to(device_);
    model_->eval();
    MakeLanes();
    RETURN_IF_ERROR(EncodePrompts(sum));
    ego_all_ = EgoFeatures(ex_, saved_.prompt.command);
    LogSelection();
    LogBound();
    sum->max_step_m = DecodeMaxStepM(o_, saved_);
    return Status::Ok();
  }

  // Batch t is clips [t * batch_size, ...): decoded on a lane, written in batch order.
  Status Run(PredictionsWriter* out, PredictSummary* sum) {
    Progress progress("driver-sft predict", static_cast<int64_t>(ex_.size()), "clips");
    auto decode = [&](int lane, size_t t) {
      torch::NoGradGuard g;  // per thread
      return DecodeBatch(*lanes_[static_cast<size_t>(lane)], BatchBegin(t), BatchBegin(t + 1));
    };
    auto write = [&](size_t t, std::vector<ClipCandidates> clips) {
      RETURN_IF_ERROR(WriteBatch(BatchBegin(t), clips, out, sum));
      progress.Add(static_cast<int64_t>(clips.size()));
      return Status::Ok();
    };
    RETURN_IF_ERROR(RunInLanes<std::vector<ClipCandidates>>(batches(), static_cast<int>(lanes_.size()), decode, write));
    progress.Finish();
    for (const auto& lane : lanes_) sum->generated_tokens += lane->sampler->generated_tokens();
    return Status::Ok();
  }

  // The step bound's hits, once the rows are decoded.
  void LogBoundHits(const PredictSummary& sum) const {
    if (sum.max_step_m <= 0) return;
    log::Info("step bound {} m: {} of {} decoded rows ({:.2f} %) had a token redrawn to keep within it ({} tokens)",
              sum.max_step_m, sum.bound_hit_rows, sum.decoded_rows,
              100.0 * static_cast<double>(sum.bound_hit_rows) / static_cast<double>(std::max<int64_t>(1, sum.decoded_rows)),
              sum.bound_redraws);
  }

 private:
  Target target() const { return saved_.prompt.target; }
  size_t batches() const { return (prompts_.size() + BatchSize() - 1) / BatchSize(); }
  size_t BatchSize() const { return static_cast<size_t>(o_.ClipsPerBatch()); }
  size_t BatchBegin(size_t t) const { return std::min(prompts_.size(), t * BatchSize()); }

  // --threads lanes on the CPU (no more than there are batches), one on a GPU.
  void MakeLanes() {
    const size_t n = (ex_.size() + BatchSize() - 1) / BatchSize();
    const int lanes = device_.is_cpu() ? static_cast<int>(std::clamp<size_t>(n, 1, LaneCount(o_.threads))) : 1;
    for (int i = 0; i < lanes; ++i) {
      lanes_.push_back(std::make_unique<Lane>(tok_, target()));
      Lane& l = *lanes_.back();
      l.sampler = std::make_unique<Sampler>(model_, l.tok, &l.grammar, SamplingOptions(), device_);
    }
    if (lanes > 1) log::Info("decoding on {} threads", lanes);
  }

  int rows_per_clip() const { return o_.samples > 0 ? o_.samples : o_.k; }
  bool ego_slots() const { return mc_.ego_tokens > 0; }

  SamplerOptions SamplingOptions() const {
    SamplerOptions s;
    s.rows_per_prompt = rows_per_clip();
    s.greedy_first = o_.samples == 0 && o_.greedy_first;
    s.constrained = o_.constrained;
    s.shared_prefix = o_.decoder == Decoder::kSharedPrefix;
    s.pick = {o_.temperature, o_.top_p, /*logprob=*/o_.samples == 0};
    s.seed = o_.seed;
    s.max_step_m = DecodeMaxStepM(o_, saved_);
    s.target = target();
    return s;
  }

  // What the step bound will and will not hold to.
  void LogBound() const {
    const double bound = DecodeMaxStepM(o_, saved_);
    if (bound <= 0 && o_.constrained && !o_.max_step_m.has_value()) {
      log::Warn("{}: config.json has no decode.max_step_m (trained before the step bound): decoding without a bound "
                "on the step between waypoints, as then; --max-step-m sets one",
                saved_.dir);
    }
    if (bound <= 0) return;
    const StepBound b(bound, target());
    int64_t unreachable = 0;
    for (const Example& e : ex_) unreachable += b.Reachable(e.speed_mps) ? 0 : 1;
    if (unreachable > 0) {
      log::Warn("{} clips drive faster than 2 x --max-step-m {} m per 0.5 s: their first step cannot keep within it "
                "and their rows decode without it", unreachable, bound);
    }
  }

  Status EncodePrompts(PredictSummary* sum) {
    const int max_new = lanes_[0]->sampler->max_new_tokens();
    PromptEncoder enc(tok_, mc_, saved_.prompt.image);
    ASSIGN_OR_RETURN(prompts_, enc.PromptAll(ex_, max_new));
    sum->truncated_prompts = enc.truncated();
    if (enc.truncated() > 0) {
      log::Warn("{} of {} prompts were longer than the context of {} tokens (with {} reserved for the answer): their "
                "reasoning was truncated",
                enc.truncated(), ex_.size(), mc_.context, max_new);
    }
    return Status::Ok();
  }

  void LogSelection() const {
    if (o_.samples == 0) return;
    const int S = o_.samples, K = o_.k;
    if (o_.select == Selection::kRisk) {
      log::Info("{} samples per clip; candidate 0 is their median, 1..{} chosen from the cluster means and the "
                "samples to lower the at-time error the samples expect{}", S, K - 1,
                target() == Target::kActions ? "" : ", their first 3 s the geometric median of the samples that pick them");
    } else {
      log::Info("{} samples per clip; candidate 0 is their median, 1..{} the means of {} clusters of them", S, K - 1, K - 1);
    }
  }

  Result<ClipBatch> MakeClipBatch(size_t b0, size_t b1) const {
    ClipBatch cb;
    cb.begin = b0;
    if (saved_.prompt.image) {
      ASSIGN_OR_RETURN(cb.images, LoadImages(ex_, mc_, b0, b1));
    }
    for (size_t i = b0; i < b1; ++i) {
      cb.prompts.push_back(prompts_[i]);
      cb.prompts.back().example = static_cast<int>(i - b0);  // indices into images / ego are batch-local
    }
    cb.ego = ego_all_.slice(0, static_cast<int64_t>(b0), static_cast<int64_t>(b1));
    return cb;
  }

  std::vector<DecodeRow> Decode(Lane& lane, const ClipBatch& cb) {
    Batch b = MakeBatch(RowPointers(cb.prompts), cb.Inputs(saved_.prompt.image, ego_slots()), false);
    ToDevice(&b, device_);
    std::vector<int64_t> prompt_len;
    std::vector<std::string> tokens;
    std::vector<double> speeds;
    for (const Encoded& e : cb.prompts) {
      prompt_len.push_back(static_cast<int64_t>(e.ids.size()));
      tokens.push_back(ex_[cb.begin + e.example].token);
      speeds.push_back(ex_[cb.begin + e.example].speed_mps);
    }
    return lane.sampler->Decode(b, prompt_len, tokens, speeds);
  }

  // --samples: each clip's candidates become the consensus ones, written back as text with the
  // target's decimals (the stored values are the text's) and scored under the model by teacher
  // forcing.
  Status ReplaceByConsensus(const Tokenizer& tok, const ClipBatch& cb, std::vector<ClipCandidates>* clips) {
    std::vector<Encoded> scored;
    std::vector<size_t> owner;
    for (size_t ci = 0; ci < clips->size(); ++ci) {
      ClipCandidates& c = (*clips)[ci];
      const Example& e = ex_[cb.begin + ci];
      const std::vector<Pairs> chosen =
          SelectCandidates(c.parsed, o_.k, o_.select, target(), e.speed_mps, DecodeMaxStepM(o_, saved_));
      c.parsed.clear();
      for (const Pairs& p : chosen) {
        std::string text = CandidateText(p, target());
        auto back = ParsePairs(text, 2, target() == Target::kActions ? 3 : 2);
        if (!back) return Status::Internal("token {}: consensus candidate '{}' does not parse", e.token, text);
        c.parsed.push_back(*back);
        Encoded sc = cb.prompts[ci];
        const std::vector<int> ids = tok.Encode(text);
        sc.ids.insert(sc.ids.end(), ids.begin(), ids.end());
        sc.ids.push_back(Tokenizer::kEos);
        scored.push_back(std::move(sc));
        owner.push_back(ci);
        c.texts.push_back(std::move(text));
      }
    }
    if (scored.empty()) return Status::Ok();
    Batch sb = MakeBatch(RowPointers(scored), cb.Inputs(saved_.prompt.image, ego_slots()), true);
    ToDevice(&sb, device_);
    const std::vector<double> lp = RowLogprobs(model_, sb);
    for (size_t i = 0; i < lp.size(); ++i) (*clips)[owner[i]].logprobs.push_back(lp[i]);
    return Status::Ok();
  }

  // Clips [b0, b1): their candidates (on a lane's thread).
  Result<std::vector<ClipCandidates>> DecodeBatch(Lane& lane, size_t b0, size_t b1) {
    ASSIGN_OR_RETURN(const ClipBatch cb, MakeClipBatch(b0, b1));
    const std::vector<DecodeRow> rows = Decode(lane, cb);
    const int S = rows_per_clip();
    std::vector<ClipCandidates> clips;
    for (size_t ci = 0; ci < cb.prompts.size(); ++ci) {
      clips.push_back(ParseRows(rows.data() + ci * S, S, lane.tok, target(), o_.samples == 0));
    }
    if (o_.samples > 0) RETURN_IF_ERROR(ReplaceByConsensus(lane.tok, cb, &clips));
    return clips;
  }

  Status WriteBatch(size_t b0, const std::vector<ClipCandidates>& clips, PredictionsWriter* out, PredictSummary* sum) {
    const int S = rows_per_clip();
    for (size_t ci = 0; ci < clips.size(); ++ci) {
      const Example& e = ex_[b0 + ci];
      std::vector<Pairs> xy;
      for (const Pairs& p : clips[ci].parsed) xy.push_back(CandidateWaypoints(p, target(), e.speed_mps));
      RETURN_IF_ERROR(
          out->AppendRow(e.token, clips[ci].texts, clips[ci].logprobs, xy, clips[ci].failures, clips[ci].bound_hits));
      sum->candidates += static_cast<int64_t>(xy.size());
      sum->parse_failures += clips[ci].failures;
      sum->decoded_rows += S;
      sum->bound_hit_rows += clips[ci].bound_hits;
      sum->bound_redraws += clips[ci].bound_redraws;
      ++sum->rows;
    }
    return Status::Ok();
  }

  const PredictOptions& o_;
  const ModelDir& saved_;
  const std::vector<Example>& ex_;
  ModelConfig mc_;
  const torch::Device device_;
  Tokenizer tok_;
  DriverLM model_;
  std::vector<std::unique_ptr<Lane>> lanes_;
  std::vector<Encoded> prompts_;
  torch::Tensor ego_all_;
};

}  // namespace

Status PredictLm(const PredictOptions& o, const ModelDir& saved, const std::vector<Example>& examples,
                 PredictionsWriter* out, PredictSummary* summary) {
  LmPredictor predictor(o, saved, examples);
  RETURN_IF_ERROR(predictor.Prepare(summary));
  RETURN_IF_ERROR(predictor.Run(out, summary));
  predictor.LogBoundHits(*summary);
  return Status::Ok();
}

}  // namespace navidrive::driver
