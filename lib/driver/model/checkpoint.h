// Internal to lib/driver (includes libtorch): the checkpoint format of a model directory.
// Weights (+ optimizer state, epoch, step when given) with a fingerprint of the config; loading
// checks the fingerprint and every parameter's shape, so a corrupt file or one written for other
// options is an error naming the file, never a silently wrong model.
#pragma once

#include <cstdint>
#include <string>

#include "util/status.h"

#include <torch/torch.h>

namespace navidrive::driver {

Status SaveCheckpoint(const std::string& path, torch::nn::Module& module, const std::string& fingerprint,
                      torch::optim::Optimizer* optimizer, int epoch, int64_t step);
Status LoadCheckpoint(const std::string& path, torch::nn::Module& module, const std::string& fingerprint,
                      torch::optim::Optimizer* optimizer, int* epoch, int64_t* step);
// The final weights alone (model.pt).
inline Status LoadWeights(const std::string& path, torch::nn::Module& module, const std::string& fingerprint) {
  return LoadCheckpoint(path, module, fingerprint, nullptr, nullptr, nullptr);
}

}  // namespace navidrive::driver
