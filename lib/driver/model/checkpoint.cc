#include <filesystem>
#include <vector>

#include "driver/model/checkpoint.h"
#include "util/interrupt.h"

namespace navidrive::driver {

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
    RegisterTemp(tmp);  // an interrupt removes it (util/interrupt.h)
    archive.save_to(tmp);
    std::filesystem::rename(tmp, path);
    UnregisterTemp(tmp);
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
