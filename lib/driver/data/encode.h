// Internal to lib/driver: an example's prompt (and target) as token ids, with the prefix slots
// that the image and ego encoders fill.
#pragma once

#include <cstdint>
#include <vector>

#include "driver/data/dataset.h"
#include "driver/data/model_config.h"
#include "driver/data/tokenizer.h"
#include "util/status.h"

namespace navidrive::driver {

// One encoded example: ids with the prefix slots (visual, then ego, after <s>) and where the
// target starts.
struct Encoded {
  std::vector<int> ids;
  int visual_begin = -1;  // index of the first visual slot, -1 when none
  int ego_begin = -1;     // index of the first ego slot, -1 when none
  int ego_end = -1;
  int target_begin = 0;   // first target token (ids[target_begin - 1] is <assistant>)
  int example = 0;        // index of the example (and of its prefix inputs)
};

class PromptEncoder {
 public:
  PromptEncoder(const Tokenizer& tok, const ModelConfig& model, bool image) : tok_(tok), model_(model), image_(image) {}

  // Prompt ids: <s> [visual slots] [ego slots] system "\n" [reasoning] user <assistant>. The
  // reasoning is cut first when the prompt plus `reserve` target tokens would not fit the
  // context; a prompt that does not fit without it is an error.
  Result<Encoded> Prompt(const Example& e, int reserve);
  // The prompt, then the target and </s>.
  Result<Encoded> Full(const Example& e);
  // Full() or Prompt(e, reserve) of every example, Encoded::example set to its index.
  Result<std::vector<Encoded>> FullAll(const std::vector<Example>& examples);
  Result<std::vector<Encoded>> PromptAll(const std::vector<Example>& examples, int reserve);

  int64_t truncated() const { return truncated_; }  // prompts whose reasoning was cut so far

 private:
  void AddPrefixSlots(Encoded* out) const;

  const Tokenizer& tok_;
  const ModelConfig& model_;
  bool image_;
  int64_t truncated_ = 0;
};

}  // namespace navidrive::driver
