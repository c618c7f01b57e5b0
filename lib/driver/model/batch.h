// Internal to lib/driver (includes libtorch): encoded examples as left-padded batches on the
// device, with the inputs of their prefix slots (front-camera images, ego features).
#pragma once

#include <cstdint>
#include <vector>

#include "driver/options.h"
#include "driver/data/encode.h"
#include "driver/model/model.h"

namespace navidrive::driver {

torch::Device TorchDevice(Device device);

// CAM_FRONT, resized with OpenCV, as a [3, H, W] float tensor in [-0.5, 0.5].
Result<torch::Tensor> LoadImage(const std::string& path, const ModelConfig& c);
// The images of examples[begin, end), errors naming the example's token.
Result<std::vector<torch::Tensor>> LoadImages(const std::vector<Example>& examples, const ModelConfig& c,
                                              size_t begin = 0, size_t end = SIZE_MAX);

// The numeric ego features of the examples [N, kNumEgoFeatures] (the ego-MLP's input and the ego
// encoder's), with the command one-hot zeroed when `with_command` is off (so --no-command hides
// it from the ego encoder as well as from the text).
torch::Tensor EgoFeatures(const std::vector<Example>& ex, bool with_command = true);

// What a batch's prefix slots are filled from, indexed by Encoded::example (either may be null).
struct PrefixInputs {
  const std::vector<torch::Tensor>* images = nullptr;
  const torch::Tensor* ego = nullptr;  // [N, kNumEgoFeatures]
};

// A left-padded batch: ids / pos [B, T], key_valid [B, T], prefix slots and their inputs; with
// targets, the flat indices of the hidden states that predict each target token, and those tokens.
struct Batch {
  torch::Tensor ids, pos, valid, targets, target_index;
  // With targets, per row the first position that predicts one, counted from its first real
  // position (the window DriverLM::HiddenAt computes the last block at).
  std::vector<int64_t> target_first;
  Prefix prefix;
  int64_t tokens = 0;
  int64_t target_tokens = 0;
};

Batch MakeBatch(const std::vector<const Encoded*>& rows, const PrefixInputs& inputs, bool with_targets);
void ToDevice(Batch* b, torch::Device d);

// Pointers to rows[begin, end).
std::vector<const Encoded*> RowPointers(const std::vector<Encoded>& rows, size_t begin = 0, size_t end = SIZE_MAX);

}  // namespace navidrive::driver
