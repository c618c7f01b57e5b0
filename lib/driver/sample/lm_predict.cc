// Prediction with the Driver LM: the prompts encoded with room for the longest answer, then per
// batch of clips the KV-cached sampler's rows (sampler.h), parsed; with --samples, the consensus
// candidates written back as text and scored under the model by teacher forcing. An ensemble
// (--model given more than once) shares the tokenizer and prompts; each of its models decodes
// its share of a clip's samples, pooled before the consensus, which is scored under the mixture.
#include <algorithm>
#include <cmath>
#include <iterator>
#include <span>

#include "driver/sample/candidates.h"
#include "driver/sample/lanes.h"
#include "driver/sample/lm_predict.h"
#include "util/logging.h"
#include "util/progress.h"
#include "driver/model/batch.h"
#include "driver/model/checkpoint.h"
#include "driver/model/lm_loss.h"
#include "driver/sample/sampler.h"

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
// are used, so every lane has its own; the models are shared, read only. One sampler per model
// (they run one after the other on the lane, sharing its tokenizer and grammar).
struct Lane {
  Lane(const Tokenizer& t, Target target) : tok(t), grammar(2, target == Target::kActions ? 3 : 2) {}
  Tokenizer tok;
  OutputGrammar grammar;
  std::vector<std::unique_ptr<Sampler>> samplers;
};

class LmPredictor {
 public:
  LmPredictor(const PredictOptions& o, std::span<const ModelDir> models, const std::vector<Example>& ex)
      : o_(o), dirs_(models), saved_(models.front()), ex_(ex), mc_(saved_.model), device_(TorchDevice(o.device)) {}

  Status Prepare(PredictSummary* sum) {
    NAVI_ASSIGN_OR_RETURN(tok_, LoadTokenizer(saved_));
    mc_.vocab_size = tok_.vocab_size();
    for (const ModelDir& dir : dirs_) {
      DriverLM model(mc_);
      NAVI_RETURN_IF_ERROR(LoadWeights(dir.WeightsPath(), *model, Fingerprint(dir.config_json)));
      model->to(device_);
      model->eval();
      models_.push_back(model);
    }
    MakeLanes();
    NAVI_RETURN_IF_ERROR(EncodePrompts(sum));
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
      NAVI_RETURN_IF_ERROR(WriteBatch(BatchBegin(t), clips, out, sum));
      progress.Add(static_cast<int64_t>(clips.size()));
      return Status::Ok();
    };
    NAVI_RETURN_IF_ERROR(RunInLanes<std::vector<ClipCandidates>>(batches(), static_cast<int>(lanes_.size()), decode, write));
    progress.Finish();
    for (const auto& lane : lanes_) {
      for (const auto& sampler : lane->samplers) sum->generated_tokens += sampler->generated_tokens();
    }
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
      for (size_t m = 0; m < models_.size(); ++m) {
        l.samplers.push_back(std::make_unique<Sampler>(models_[m], l.tok, &l.grammar, SamplingOptions(m), device_));
      }
    }
    if (lanes > 1) log::Info("decoding on {} threads", lanes);
  }

  int rows_per_clip() const { return o_.samples > 0 ? o_.samples : o_.k; }
  // Model m's share of a clip's rows: all of them without an ensemble.
  int RowsOf(size_t m) const {
    const int n = static_cast<int>(models_.size()), rows = rows_per_clip();
    return rows / n + (static_cast<int>(m) < rows % n ? 1 : 0);
  }
  bool ego_slots() const { return mc_.ego_tokens > 0; }

  // Model m's sampler: its share of the rows, which draw with the RNGs of the rows they are in the
  // clip's samples (so an ensemble of one model given twice samples what the model does alone).
  SamplerOptions SamplingOptions(size_t m) const {
    SamplerOptions s;
    s.rows_per_prompt = RowsOf(m);
    for (size_t j = 0; j < m; ++j) s.first_row += RowsOf(j);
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
    const int max_new = lanes_[0]->samplers[0]->max_new_tokens();
    PromptEncoder enc(tok_, mc_, saved_.prompt.image);
    NAVI_ASSIGN_OR_RETURN(prompts_, enc.PromptAll(ex_, max_new));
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
    if (models_.size() > 1) {
      log::Info("an ensemble of {} models: each decodes {}{} of a clip's samples, pooled", models_.size(), RowsOf(0),
                RowsOf(0) == RowsOf(models_.size() - 1) ? "" : " or one fewer");
    }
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
      NAVI_ASSIGN_OR_RETURN(cb.images, LoadImages(ex_, mc_, b0, b1));
    }
    for (size_t i = b0; i < b1; ++i) {
      cb.prompts.push_back(prompts_[i]);
      cb.prompts.back().example = static_cast<int>(i - b0);  // indices into images / ego are batch-local
    }
    cb.ego = ego_all_.slice(0, static_cast<int64_t>(b0), static_cast<int64_t>(b1));
    return cb;
  }

  // Each model's rows (rows_per_prompt = RowsOf(m) per clip), one after the other.
  std::vector<std::vector<DecodeRow>> Decode(Lane& lane, const ClipBatch& cb) {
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
    std::vector<std::vector<DecodeRow>> rows;
    for (const auto& sampler : lane.samplers) rows.push_back(sampler->Decode(b, prompt_len, tokens, speeds));
    return rows;
  }

  // The candidates' log-probabilities under the model, or under an ensemble's mixture: the log of
  // its models' mean probability (the pooled samples are the mixture's).
  std::vector<double> ScoreRows(const Batch& b) {
    std::vector<double> lp = RowLogprobs(models_[0], b);
    if (models_.size() == 1) return lp;
    std::vector<std::vector<double>> each = {lp};
    for (size_t m = 1; m < models_.size(); ++m) each.push_back(RowLogprobs(models_[m], b));
    for (size_t i = 0; i < lp.size(); ++i) {
      double top = each[0][i];
      for (const auto& e : each) top = std::max(top, e[i]);
      double sum = 0;
      for (const auto& e : each) sum += std::exp(e[i] - top);
      lp[i] = top + std::log(sum / static_cast<double>(each.size()));
    }
    return lp;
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
    const std::vector<double> lp = ScoreRows(sb);
    for (size_t i = 0; i < lp.size(); ++i) (*clips)[owner[i]].logprobs.push_back(lp[i]);
    return Status::Ok();
  }

  // Clips [b0, b1): their candidates (on a lane's thread).
  Result<std::vector<ClipCandidates>> DecodeBatch(Lane& lane, size_t b0, size_t b1) {
    NAVI_ASSIGN_OR_RETURN(const ClipBatch cb, MakeClipBatch(b0, b1));
    std::vector<std::vector<DecodeRow>> rows = Decode(lane, cb);
    std::vector<ClipCandidates> clips;
    for (size_t ci = 0; ci < cb.prompts.size(); ++ci) {
      std::vector<DecodeRow> own;  // the clip's rows of every model, in model order
      for (size_t m = 0; m < rows.size(); ++m) {
        const size_t n = static_cast<size_t>(RowsOf(m));
        std::move(rows[m].begin() + ci * n, rows[m].begin() + (ci + 1) * n, std::back_inserter(own));
      }
      clips.push_back(ParseRows(own.data(), static_cast<int>(own.size()), lane.tok, target(), o_.samples == 0));
    }
    if (o_.samples > 0) NAVI_RETURN_IF_ERROR(ReplaceByConsensus(lane.tok, cb, &clips));
    return clips;
  }

  Status WriteBatch(size_t b0, const std::vector<ClipCandidates>& clips, PredictionsWriter* out, PredictSummary* sum) {
    const int S = rows_per_clip();
    for (size_t ci = 0; ci < clips.size(); ++ci) {
      const Example& e = ex_[b0 + ci];
      std::vector<Pairs> xy;
      for (const Pairs& p : clips[ci].parsed) xy.push_back(CandidateWaypoints(p, target(), e.speed_mps));
      NAVI_RETURN_IF_ERROR(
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
  const std::span<const ModelDir> dirs_;
  const ModelDir& saved_;  // dirs_[0]: its prompt, tokenizer and step bound are every model's
  const std::vector<Example>& ex_;
  ModelConfig mc_;
  const torch::Device device_;
  Tokenizer tok_;
  std::vector<DriverLM> models_;
  std::vector<std::unique_ptr<Lane>> lanes_;
  std::vector<Encoded> prompts_;
  torch::Tensor ego_all_;
};

}  // namespace

Status PredictLm(const PredictOptions& o, std::span<const ModelDir> models, const std::vector<Example>& examples,
                 PredictionsWriter* out, PredictSummary* summary) {
  LmPredictor predictor(o, models, examples);
  NAVI_RETURN_IF_ERROR(predictor.Prepare(summary));
  NAVI_RETURN_IF_ERROR(predictor.Run(out, summary));
  predictor.LogBoundHits(*summary);
  return Status::Ok();
}

}  // namespace navidrive::driver
