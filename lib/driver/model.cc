#include <cmath>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "driver/tokenizer.h"
#include "util/file.h"
#include "util/version.h"
// after the navidrive headers (see model.h)
#include "driver/model.h"

namespace navidrive::driver {

namespace nn = torch::nn;

bool ModelConfig::Check(std::string* why) const {
  if (kind != "lm" && kind != "mlp") return *why = "--model must be lm or mlp", false;
  if (d_model < 8 || n_layers < 1 || n_heads < 1 || d_model % n_heads != 0) {
    return *why = "d_model must be >= 8 and divisible by n_heads; n_layers >= 1", false;
  }
  if (context < 64) return *why = "--context must be >= 64", false;
  if (numbers != "digits" && numbers != "pieces") return *why = "--number-tokens must be digits or pieces", false;
  const int min_vocab = 260 + (numbers == "pieces" ? Tokenizer::kNumberPieces : 0);
  if (vocab_size < min_vocab) {
    return *why = fmt::format("--vocab-size must be >= {} with --number-tokens {}", min_vocab, numbers), false;
  }
  if (image && (image_h < 16 || image_w < 16 || visual_tokens != 8)) {
    return *why = "image encoder needs images of at least 16 x 16 and 8 visual tokens", false;
  }
  if (ego_tokens < 0 || ego_tokens > 16) return *why = "--ego-tokens must be in [0, 16]", false;
  return true;
}

Result<ModelConfig> PresetConfig(const std::string& preset) {
  ModelConfig c;
  c.preset = preset;
  if (preset == "tiny") {
    c.vocab_size = 512, c.d_model = 64, c.n_layers = 2, c.n_heads = 2, c.d_ff = 256, c.context = 512;
    c.ego_tokens = 4;
  } else if (preset == "small") {
    c.vocab_size = 2048, c.d_model = 256, c.n_layers = 6, c.n_heads = 8, c.d_ff = 1024, c.context = 1024;
    c.ego_tokens = 4;
  } else {
    return Status::InvalidArgument("--preset '{}': expected tiny or small", preset);
  }
  return c;
}

ImageEncoderImpl::ImageEncoderImpl(const ModelConfig& c) {
  c1 = register_module("c1", nn::Conv2d(nn::Conv2dOptions(3, 16, 5).stride(2).padding(2)));
  c2 = register_module("c2", nn::Conv2d(nn::Conv2dOptions(16, 32, 3).stride(2).padding(1)));
  c3 = register_module("c3", nn::Conv2d(nn::Conv2dOptions(32, 64, 3).stride(2).padding(1)));
  c4 = register_module("c4", nn::Conv2d(nn::Conv2dOptions(64, c.d_model, 3).stride(2).padding(1)));
}

torch::Tensor ImageEncoderImpl::forward(const torch::Tensor& images) {
  auto x = torch::relu(c1(images));
  x = torch::relu(c2(x));
  x = torch::relu(c3(x));
  x = c4(x);
  x = torch::adaptive_avg_pool2d(x, {tokens_h, tokens_w});  // [B, D, 2, 4]
  return x.flatten(2).transpose(1, 2);                     // [B, 8, D]
}

namespace {

// Normalized ego inputs are clamped to +-kEgoClampSigma: a heading flip in the pose fallback
// (a yaw rate of -7.5 rad/s, 88 sigma, seen in the traj-train hold-out) would otherwise drive the
// encoders far outside anything trained (no traj-train training window exceeds 10 sigma).
constexpr double kEgoClampSigma = 10.0;

torch::Tensor NormalizeEgo(const torch::Tensor& features, const torch::Tensor& mean, const torch::Tensor& std) {
  return ((features - mean) / std).clamp(-kEgoClampSigma, kEgoClampSigma);
}

}  // namespace

EgoEncoderImpl::EgoEncoderImpl(const ModelConfig& c) : tokens(c.ego_tokens), d_model(c.d_model) {
  fc1 = register_module("fc1", nn::Linear(kNumEgoFeatures, c.d_model));
  fc2 = register_module("fc2", nn::Linear(c.d_model, c.ego_tokens * c.d_model));
  in_mean = register_buffer("in_mean", torch::zeros({kNumEgoFeatures}));
  in_std = register_buffer("in_std", torch::ones({kNumEgoFeatures}));
}

torch::Tensor EgoEncoderImpl::forward(const torch::Tensor& features) {
  auto x = torch::gelu(fc1(NormalizeEgo(features, in_mean, in_std)));
  return fc2(x).view({features.size(0), tokens, d_model});
}

BlockImpl::BlockImpl(const ModelConfig& c) : n_heads(c.n_heads) {
  ln1 = register_module("ln1", nn::LayerNorm(nn::LayerNormOptions({c.d_model})));
  ln2 = register_module("ln2", nn::LayerNorm(nn::LayerNormOptions({c.d_model})));
  qkv = register_module("qkv", nn::Linear(c.d_model, 3 * c.d_model));
  proj = register_module("proj", nn::Linear(c.d_model, c.d_model));
  fc1 = register_module("fc1", nn::Linear(c.d_model, c.d_ff));
  fc2 = register_module("fc2", nn::Linear(c.d_ff, c.d_model));
}

torch::Tensor BlockImpl::forward(const torch::Tensor& x, const torch::Tensor& mask, LayerCache* cache) {
  const int64_t B = x.size(0), T = x.size(1), D = x.size(2), hd = D / n_heads;
  auto qkv_out = qkv(ln1(x)).view({B, T, 3, n_heads, hd}).permute({2, 0, 3, 1, 4});  // [3, B, H, T, hd]
  auto q = qkv_out[0], k = qkv_out[1], v = qkv_out[2];
  if (cache != nullptr && cache->capacity > 0) {
    if (!cache->k.defined()) {
      cache->k = torch::empty({B, n_heads, cache->capacity, hd}, k.options());
      cache->v = torch::empty({B, n_heads, cache->capacity, hd}, v.options());
      cache->len = 0;
    }
    TORCH_CHECK(cache->len + T <= cache->capacity, "KV cache of ", cache->capacity, " positions overflows");
    cache->k.narrow(2, cache->len, T).copy_(k);
    cache->v.narrow(2, cache->len, T).copy_(v);
    cache->len += T;
    k = cache->k.narrow(2, 0, cache->len);
    v = cache->v.narrow(2, 0, cache->len);
  } else if (cache != nullptr) {
    if (cache->k.defined()) {
      k = torch::cat({cache->k, k}, 2);
      v = torch::cat({cache->v, v}, 2);
    }
    cache->k = k;
    cache->v = v;
    cache->len = k.size(2);
  }
  auto att = torch::matmul(q, k.transpose(-2, -1)) * (1.0 / std::sqrt(static_cast<double>(hd)));
  // -1e9, not -inf: a left-pad query that may attend to nothing gets a uniform (ignored) row
  // instead of NaN.
  att = att.masked_fill(mask.logical_not(), -1e9);
  att = torch::softmax(att, -1);
  auto y = torch::matmul(att, v).transpose(1, 2).reshape({B, T, D});
  auto h = x + proj(y);
  return h + fc2(torch::gelu(fc1(ln2(h))));
}

DriverLMImpl::DriverLMImpl(const ModelConfig& c) : config(c) {
  tok_emb = register_module("tok_emb", nn::Embedding(c.vocab_size, c.d_model));
  pos_emb = register_module("pos_emb", nn::Embedding(c.context, c.d_model));
  for (int i = 0; i < c.n_layers; ++i) blocks.push_back(register_module("block" + std::to_string(i), Block(c)));
  ln_f = register_module("ln_f", nn::LayerNorm(nn::LayerNormOptions({c.d_model})));
  if (c.image) image_encoder = register_module("image_encoder", ImageEncoder(c));
  if (c.ego_tokens > 0) ego_encoder = register_module("ego_encoder", EgoEncoder(c));
  // GPT-2 initialization: N(0, 0.02), residual projections scaled by 1/sqrt(2 L).
  torch::NoGradGuard guard;
  for (auto& p : named_parameters()) {
    const std::string& name = p.key();
    if (name.find("image_encoder") != std::string::npos || name.find("ego_encoder") != std::string::npos) continue;
    if (name.find("ln") != std::string::npos) continue;
    if (name.size() >= 4 && name.compare(name.size() - 4, 4, "bias") == 0) {
      p.value().zero_();
    } else if (name.find("proj.weight") != std::string::npos || name.find("fc2.weight") != std::string::npos) {
      p.value().normal_(0, 0.02 / std::sqrt(2.0 * c.n_layers));
    } else {
      p.value().normal_(0, 0.02);
    }
  }
}

torch::Tensor DriverLMImpl::Hidden(const torch::Tensor& ids, const torch::Tensor& pos, const torch::Tensor& key_valid,
                                   const Prefix& prefix, std::vector<LayerCache>* cache) {
  const int64_t T = ids.size(1), Tk = key_valid.size(1), past = Tk - T;
  auto x = tok_emb(ids);
  if (config.image && prefix.images.defined() && prefix.is_visual.defined()) {
    auto vis = image_encoder(prefix.images);  // [B, V, D], fills the is_visual slots row by row
    x = x.masked_scatter(prefix.is_visual.unsqueeze(-1).expand_as(x), vis.to(x.dtype()));
  }
  if (config.ego_tokens > 0 && prefix.ego.defined() && prefix.is_ego.defined()) {
    auto ego = ego_encoder(prefix.ego);  // [B, E, D], fills the is_ego slots row by row
    x = x.masked_scatter(prefix.is_ego.unsqueeze(-1).expand_as(x), ego.to(x.dtype()));
  }
  x = x + pos_emb(pos);
  auto opts = torch::TensorOptions().device(ids.device());
  auto qi = torch::arange(past, past + T, opts.dtype(torch::kLong)).unsqueeze(1);
  auto ki = torch::arange(0, Tk, opts.dtype(torch::kLong)).unsqueeze(0);
  auto mask = (ki <= qi).unsqueeze(0).unsqueeze(0) & key_valid.unsqueeze(1).unsqueeze(1);  // [B, 1, T, Tk]
  if (cache != nullptr && cache->size() != blocks.size()) cache->resize(blocks.size());
  for (size_t i = 0; i < blocks.size(); ++i) x = blocks[i]->forward(x, mask, cache ? &(*cache)[i] : nullptr);
  return ln_f(x);
}

EgoMlpImpl::EgoMlpImpl(const ModelConfig& c) {
  net = register_module("net", nn::Sequential());
  int in = kNumEgoFeatures;
  for (int i = 0; i < c.mlp_layers - 1; ++i) {
    net->push_back(nn::Linear(in, c.mlp_hidden));
    net->push_back(nn::GELU());
    in = c.mlp_hidden;
  }
  net->push_back(nn::Linear(in, 2 * kNumFuture));
  in_mean = register_buffer("in_mean", torch::zeros({kNumEgoFeatures}));
  in_std = register_buffer("in_std", torch::ones({kNumEgoFeatures}));
  out_scale = register_buffer("out_scale", torch::ones({2 * kNumFuture}));
}

torch::Tensor EgoMlpImpl::forward(const torch::Tensor& features) {
  return net->forward(NormalizeEgo(features, in_mean, in_std)) * out_scale;
}

int64_t CountParameters(torch::nn::Module& m) {
  int64_t n = 0;
  for (const auto& p : m.parameters()) n += p.numel();
  return n;
}

namespace {

nlohmann::ordered_json ModelJson(const ModelConfig& c) {
  return {{"kind", c.kind},       {"preset", c.preset},     {"vocab_size", c.vocab_size},
          {"numbers", c.numbers},
          {"d_model", c.d_model}, {"n_layers", c.n_layers}, {"n_heads", c.n_heads},
          {"d_ff", c.d_ff},       {"context", c.context},   {"image", c.image},
          {"image_h", c.image_h}, {"image_w", c.image_w},   {"visual_tokens", c.visual_tokens},
          {"ego_tokens", c.ego_tokens},
          {"mlp_hidden", c.mlp_hidden}, {"mlp_layers", c.mlp_layers}};
}

}  // namespace

std::string ConfigJson(const ModelConfig& model, const PromptOptions& prompt, const std::string& tokenizer_hash) {
  nlohmann::ordered_json j;
  j["format"] = "navidrive-driver";
  j["format_version"] = 1;
  j["producer_version"] = std::string(kVersion);
  j["model"] = ModelJson(model);
  j["prompt"] = {{"reason", prompt.reason},
                 {"command", prompt.command},
                 {"image", prompt.image},
                 {"target", TargetName(prompt.target)}};
  j["tokenizer_hash"] = tokenizer_hash;
  return j.dump(2) + "\n";
}

Status ParseConfigJson(const std::string& path, const std::string& text, ModelConfig* model, PromptOptions* prompt,
                       std::string* tokenizer_hash) {
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object() || j.value("format", "") != "navidrive-driver") {
    return Status::InvalidData("{} is not a navidrive Driver config", path);
  }
  try {
    const auto& m = j.at("model");
    model->kind = m.at("kind");
    model->preset = m.at("preset");
    model->vocab_size = m.at("vocab_size");
    model->numbers = m.value("numbers", "digits");  // configs written before the pieces mode spell digits
    model->d_model = m.at("d_model");
    model->n_layers = m.at("n_layers");
    model->n_heads = m.at("n_heads");
    model->d_ff = m.at("d_ff");
    model->context = m.at("context");
    model->image = m.at("image");
    model->image_h = m.at("image_h");
    model->image_w = m.at("image_w");
    model->visual_tokens = m.at("visual_tokens");
    model->ego_tokens = m.value("ego_tokens", 0);  // configs written before the ego encoder have none
    model->mlp_hidden = m.at("mlp_hidden");
    model->mlp_layers = m.at("mlp_layers");
    const auto& p = j.at("prompt");
    prompt->reason = p.at("reason");
    prompt->command = p.at("command");
    prompt->image = p.at("image");
    ASSIGN_OR_RETURN(prompt->target, ParseTarget(p.at("target").get<std::string>()));
    *tokenizer_hash = j.at("tokenizer_hash");
  } catch (const std::exception& e) {
    return Status::InvalidData("{}: malformed Driver config: {}", path, e.what());
  }
  std::string why;
  if (!model->Check(&why)) return Status::InvalidData("{}: {}", path, why);
  return Status::Ok();
}

Status SaveCheckpoint(const std::string& path, torch::nn::Module& module, const std::string& fingerprint,
                      torch::optim::Optimizer* optimizer, int epoch, int64_t step) {
  try {
    torch::serialize::OutputArchive archive;
    module.save(archive);
    archive.write("navidrive.fingerprint", c10::IValue(fingerprint));
    archive.write("navidrive.epoch", c10::IValue(static_cast<int64_t>(epoch)));
    archive.write("navidrive.step", c10::IValue(step));
    if (optimizer != nullptr) {
      torch::serialize::OutputArchive opt;
      optimizer->save(opt);
      archive.write("optimizer", opt);
    }
    const std::string tmp = path + ".tmp";
    archive.save_to(tmp);
    std::filesystem::rename(tmp, path);
  } catch (const std::exception& e) {
    return Status::IOError("writing checkpoint {}: {}", path, e.what());
  }
  return Status::Ok();
}

Status LoadCheckpoint(const std::string& path, torch::nn::Module& module, const std::string& fingerprint,
                      torch::optim::Optimizer* optimizer, int* epoch, int64_t* step) {
  if (!std::filesystem::exists(path)) return Status::NotFound("checkpoint {} does not exist", path);
  std::vector<std::pair<std::string, std::vector<int64_t>>> shapes;
  for (const auto& p : module.named_parameters()) shapes.emplace_back(p.key(), p.value().sizes().vec());
  for (const auto& b : module.named_buffers()) shapes.emplace_back(b.key(), b.value().sizes().vec());
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(path);
    c10::IValue fp;
    if (!archive.try_read("navidrive.fingerprint", fp) || !fp.isString()) {
      return Status::InvalidData("checkpoint {} has no navidrive fingerprint: not a Driver checkpoint", path);
    }
    if (fp.toStringRef() != fingerprint) {
      return Status::InvalidData(
          "checkpoint {} was written for another model or tokenizer (fingerprint {} != {} of config.json)", path,
          fp.toStringRef(), fingerprint);
    }
    module.load(archive);
    c10::IValue e, s;
    if (epoch && archive.try_read("navidrive.epoch", e)) *epoch = static_cast<int>(e.toInt());
    if (step && archive.try_read("navidrive.step", s)) *step = s.toInt();
    if (optimizer != nullptr) {
      torch::serialize::InputArchive opt;
      if (!archive.try_read("optimizer", opt)) {
        return Status::InvalidData("checkpoint {} has no optimizer state: cannot resume from it", path);
      }
      optimizer->load(opt);
    }
  } catch (const std::exception& e) {
    std::string what = e.what();
    if (what.size() > 300) what = what.substr(0, 300) + "...";
    return Status::InvalidData("checkpoint {} is corrupt or does not match the model: {}", path, what);
  }
  // InputArchive::read replaces tensors wholesale; a shape that changed means another config.
  size_t i = 0;
  for (const auto& p : module.named_parameters()) {
    if (p.value().sizes().vec() != shapes[i].second) {
      return Status::InvalidData("checkpoint {}: parameter {} has another shape than the config implies", path,
                                 p.key());
    }
    ++i;
  }
  return Status::Ok();
}

}  // namespace navidrive::driver
