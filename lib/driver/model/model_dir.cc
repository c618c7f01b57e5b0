#include "driver/model/model_dir.h"

#include <cmath>
#include <string_view>
#include <vector>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "util/file.h"
#include "util/hash.h"
#include "util/version.h"

namespace navidrive::driver {

namespace fs = std::filesystem;

namespace {

nlohmann::ordered_json ModelJson(const ModelConfig& c) {
  return {{"kind", ModelKindName(c.kind)},
          {"preset", PresetName(c.preset)},
          {"vocab_size", c.vocab_size},
          {"numbers", NumberTokensName(c.numbers)},
          {"d_model", c.d_model},
          {"n_layers", c.n_layers},
          {"n_heads", c.n_heads},
          {"d_ff", c.d_ff},
          {"context", c.context},
          {"image", c.image},
          {"image_h", c.image_h},
          {"image_w", c.image_w},
          {"visual_tokens", kVisualTokens},
          {"ego_tokens", c.ego_tokens},
          {"mlp_hidden", c.mlp_hidden},
          {"mlp_layers", c.mlp_layers}};
}

// Throws nlohmann's exceptions on missing keys and wrong types (ParseConfigJson catches them).
Status ParseModelJson(const nlohmann::json& m, ModelConfig* model) {
  NAVI_ASSIGN_OR_RETURN(model->kind, ParseModelKind(m.at("kind").get<std::string>()));
  NAVI_ASSIGN_OR_RETURN(model->preset, ParsePreset(m.at("preset").get<std::string>()));
  model->vocab_size = m.at("vocab_size");
  // configs written before the pieces mode spell digits
  NAVI_ASSIGN_OR_RETURN(model->numbers, ParseNumberTokens(m.value("numbers", "digits")));
  model->d_model = m.at("d_model");
  model->n_layers = m.at("n_layers");
  model->n_heads = m.at("n_heads");
  model->d_ff = m.at("d_ff");
  model->context = m.at("context");
  model->image = m.at("image");
  model->image_h = m.at("image_h");
  model->image_w = m.at("image_w");
  // written for the readers of earlier versions; no value but the encoder's own can occur
  const int visual_tokens = m.value("visual_tokens", kVisualTokens);
  if (visual_tokens != kVisualTokens) {
    return Status::InvalidData("visual_tokens is {}; the image encoder makes {}", visual_tokens, kVisualTokens);
  }
  model->ego_tokens = m.value("ego_tokens", 0);  // configs written before the ego encoder have none
  model->mlp_hidden = m.at("mlp_hidden");
  model->mlp_layers = m.at("mlp_layers");
  return Status::Ok();
}

// A double as the configs spell their numbers: integral values without a fraction ("25").
nlohmann::ordered_json ConfigNumber(double v) {
  if (v == std::floor(v) && std::abs(v) < 1e15) return static_cast<int64_t>(v);
  return v;
}

// Configs written before the step bound have no "decode": no bound (max_step_m 0).
void ParseDecodeJson(const nlohmann::json& j, ModelConfig* model) {
  model->max_step_m = j.contains("decode") ? j.at("decode").at("max_step_m").get<double>() : 0.0;
}

Status ParsePromptJson(const nlohmann::json& p, PromptOptions* prompt) {
  prompt->reason = p.at("reason");
  // configs before --reason-from have none: their own reasoning
  if (p.contains("reason_from")) {
    NAVI_ASSIGN_OR_RETURN(prompt->reason_from, ParseReasonFrom(p.at("reason_from").get<std::string>()));
  }
  prompt->command = p.at("command");
  prompt->image = p.at("image");
  NAVI_ASSIGN_OR_RETURN(prompt->target, ParseTarget(p.at("target").get<std::string>()));
  return Status::Ok();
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
  // written only when it is not the default, so that the other configs keep their bytes
  if (prompt.reason_from != ReasonFrom::kOwn) j["prompt"]["reason_from"] = ReasonFromName(prompt.reason_from);
  // only the LM decodes; the ego-MLP's config keeps its bytes
  if (model.kind == ModelKind::kLm && model.max_step_m > 0) j["decode"] = {{"max_step_m", ConfigNumber(model.max_step_m)}};
  j["tokenizer_hash"] = tokenizer_hash;
  return j.dump(2) + "\n";
}

Status ParseConfigJson(const std::string& path, const std::string& text, ModelConfig* model, PromptOptions* prompt,
                       std::string* tokenizer_hash) {
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object() || j.value("format", "") != "navidrive-driver") {
    return Status::InvalidData("{} is not a navidrive Driver config", path);
  }
  Status parsed;
  try {
    parsed = ParseModelJson(j.at("model"), model);
    if (parsed.ok()) parsed = ParsePromptJson(j.at("prompt"), prompt);
    ParseDecodeJson(j, model);
    *tokenizer_hash = j.at("tokenizer_hash");
  } catch (const std::exception& e) {
    return Status::InvalidData("{}: malformed Driver config: {}", path, e.what());
  }
  if (!parsed.ok()) return Status::InvalidData("{}: {}", path, parsed.message());
  const Status valid = model->Check();
  if (!valid.ok()) return Status::InvalidData("{}: {}", path, valid.message());
  return Status::Ok();
}

std::string Fingerprint(const std::string& config_json) {
  // The decode options do not change the weights: the fingerprint is that of the config without
  // them, so editing a model's bound keeps its weights, and a model trained with a bound has the
  // fingerprint of the same model's config written before there was one.
  nlohmann::ordered_json j = nlohmann::ordered_json::parse(config_json, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("decode")) return HashBytes(config_json);
  j.erase("decode");
  return HashBytes(j.dump(2) + "\n");
}

double DecodeMaxStepM(const PredictOptions& o, const ModelDir& saved) {
  if (saved.model.kind != ModelKind::kLm || !o.constrained) return 0;
  return o.max_step_m.has_value() ? *o.max_step_m : saved.model.max_step_m;
}

std::string ModelDir::WeightsPath() const { return (fs::path(dir) / "model.pt").string(); }

Status MarkIncomplete(const std::string& dir) {
  return WriteFileAtomic((fs::path(dir) / kIncompleteMarker).string(),
                         "driver-sft train has not finished this model: model.pt is not written yet\n");
}

Status CreateMarkedModelDir(const std::string& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec)) return MarkIncomplete(dir);
  const fs::path parent = fs::path(dir).parent_path();
  if (!parent.empty()) fs::create_directories(parent, ec);
  if (ec) return Status::IOError("{}: cannot create {}: {}", dir, parent.string(), ec.message());
  NAVI_ASSIGN_OR_RETURN(auto fresh, AtomicDirectory::Create(dir));
  NAVI_RETURN_IF_ERROR(MarkIncomplete(fresh->path()));
  return fresh->Commit();
}

Status MarkComplete(const std::string& dir) {
  std::error_code ec;
  fs::remove(fs::path(dir) / kIncompleteMarker, ec);
  if (ec) return Status::IOError("{}: cannot remove {}: {}", dir, kIncompleteMarker, ec.message());
  return Status::Ok();
}

bool IsCompleteModelDir(const std::string& dir) {
  std::error_code ec;
  return fs::exists(fs::path(dir) / "model.pt", ec) && !fs::exists(fs::path(dir) / kIncompleteMarker, ec);
}

Status WriteRunIdentity(const std::string& dir, const RunIdentity& id) {
  const fs::path path = fs::path(dir) / kRunIdentityFile;
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  if (ec) return Status::IOError("{}: cannot create {}: {}", dir, path.parent_path().string(), ec.message());
  const nlohmann::ordered_json j = {{"seed", id.seed}, {"schedule_hash", id.schedule_hash}};
  return WriteFileAtomic(path.string(), j.dump(2) + "\n");
}

Result<std::optional<RunIdentity>> ReadRunIdentity(const std::string& dir) {
  const std::string path = (fs::path(dir) / kRunIdentityFile).string();
  std::error_code ec;
  if (!fs::exists(path, ec)) return std::optional<RunIdentity>();
  NAVI_ASSIGN_OR_RETURN(const std::string text, ReadFileToString(path));
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  RunIdentity id;
  if (j.is_discarded() || !j.is_object() || !j.contains("seed") || !j["seed"].is_number_unsigned() ||
      !j.contains("schedule_hash") || !j["schedule_hash"].is_string()) {
    return Status::InvalidData("{}: not a run identity (seed, schedule_hash)", path);
  }
  id.seed = j["seed"].get<uint64_t>();
  id.schedule_hash = j["schedule_hash"].get<std::string>();
  return std::optional<RunIdentity>(id);
}

namespace {

// The files of a run in its model directory (driver.h), and its TensorBoard event files.
constexpr const char* kRunFiles[] = {"config.json", "tokenizer.json", "model.pt", "metrics.csv", "checkpoints",
                                     kIncompleteMarker};
bool IsEventFile(const std::string& name) { return name.rfind("events.out.tfevents.", 0) == 0; }

}  // namespace

bool HoldsRun(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return false;
  for (const char* name : kRunFiles) {
    if (fs::exists(fs::symlink_status(fs::path(dir) / name, ec))) return true;
  }
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (IsEventFile(it->path().filename().string())) return true;
  }
  return false;
}

bool HoldsWeights(const std::string& dir) {
  std::error_code ec;
  if (fs::exists(fs::path(dir) / "model.pt", ec)) return true;
  for (fs::directory_iterator it(fs::path(dir) / "checkpoints", ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().extension() == ".pt") return true;
  }
  return false;
}

Status RemoveRun(const std::string& dir) {
  // Marked first: a run killed while the old one is removed leaves a directory predict refuses.
  NAVI_RETURN_IF_ERROR(MarkIncomplete(dir));
  std::vector<fs::path> doomed;
  std::error_code ec;
  for (const char* name : kRunFiles) {
    if (name != std::string_view(kIncompleteMarker)) doomed.push_back(fs::path(dir) / name);
  }
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (IsEventFile(it->path().filename().string())) doomed.push_back(it->path());
  }
  for (const fs::path& p : doomed) {
    fs::remove_all(p, ec);
    if (ec) return Status::IOError("{}: cannot remove {}: {}", dir, p.string(), ec.message());
  }
  return Status::Ok();
}

Result<ModelDir> ReadModelDir(const std::string& dir) {
  std::error_code ec;
  if (fs::exists(fs::path(dir) / kIncompleteMarker, ec)) {
    return Status::InvalidData(
        "{} is an incomplete model directory ({} is there: its training was killed, failed or is still running); "
        "train it again, or continue it with driver-sft train --resume --out {}",
        dir, (fs::path(dir) / kIncompleteMarker).string(), dir);
  }
  ModelDir d;
  d.dir = dir;
  const std::string path = (fs::path(dir) / "config.json").string();
  NAVI_ASSIGN_OR_RETURN(d.config_json, ReadFileToString(path));
  NAVI_RETURN_IF_ERROR(ParseConfigJson(path, d.config_json, &d.model, &d.prompt, &d.tokenizer_hash));
  return d;
}

Result<Tokenizer> LoadTokenizer(const ModelDir& saved) {
  const std::string path = (fs::path(saved.dir) / "tokenizer.json").string();
  NAVI_ASSIGN_OR_RETURN(const std::string text, ReadFileToString(path));
  if (HashBytes(text) != saved.tokenizer_hash) {
    return Status::InvalidData("{}: tokenizer.json does not match the hash in config.json", saved.dir);
  }
  auto tok = Tokenizer::FromJson(text);
  if (!tok.ok()) return tok.status().WithContext(path);
  return tok;
}

}  // namespace navidrive::driver
