// Internal to lib/driver (includes libtorch): the input normalization of the ego features (the
// ego-MLP's and the LM's ego encoder's), set from the training set.
#pragma once

#include "driver/data/dataset.h"

#include <torch/torch.h>

namespace navidrive::driver {

// Continuous features by the training set's mean / std (a floor of 0.01 keeps a feature
// constant in training from blowing up elsewhere); the command one-hot stays as it is, so a
// command absent from training reads as 1, not as (1 - 0) / floor.
void SetEgoNormalization(const torch::Tensor& train_features, torch::Tensor& mean, torch::Tensor& std);

}  // namespace navidrive::driver
