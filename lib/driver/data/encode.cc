#include "driver/data/encode.h"

namespace navidrive::driver {

void PromptEncoder::AddPrefixSlots(Encoded* out) const {
  if (image_) {
    out->visual_begin = static_cast<int>(out->ids.size());
    out->ids.insert(out->ids.end(), kVisualTokens, Tokenizer::kPad);
  }
  if (model_.ego_tokens > 0) {
    out->ego_begin = static_cast<int>(out->ids.size());
    out->ids.insert(out->ids.end(), model_.ego_tokens, Tokenizer::kPad);
    out->ego_end = static_cast<int>(out->ids.size());
  }
}

Result<Encoded> PromptEncoder::Prompt(const Example& e, int reserve) {
  Encoded out;
  out.ids.push_back(Tokenizer::kBos);
  AddPrefixSlots(&out);
  std::vector<int> sys = tok_.Encode(e.system + "\n");
  std::vector<int> reason =
      e.reasoning.empty() ? std::vector<int>{} : tok_.Encode("Navigator reasoning:\n" + e.reasoning + "\n");
  std::vector<int> user = tok_.Encode(e.user);
  const int64_t fixed = static_cast<int64_t>(out.ids.size() + sys.size() + user.size()) + 1 + reserve;
  if (fixed + static_cast<int64_t>(reason.size()) > model_.context) {
    const int64_t room = model_.context - fixed;
    if (room < 0) {
      return Status::InvalidData(
          "token {}: the prompt without reasoning is {} tokens, {} with the target, over the context of {}", e.token,
          fixed - reserve, fixed, model_.context);
    }
    reason.resize(room);
    ++truncated_;
  }
  for (auto* v : {&sys, &reason, &user}) out.ids.insert(out.ids.end(), v->begin(), v->end());
  out.ids.push_back(Tokenizer::kSep);
  out.target_begin = static_cast<int>(out.ids.size());
  return out;
}

Result<Encoded> PromptEncoder::Full(const Example& e) {
  std::vector<int> target = tok_.Encode(e.target);
  target.push_back(Tokenizer::kEos);
  NAVI_ASSIGN_OR_RETURN(Encoded out, Prompt(e, static_cast<int>(target.size())));
  out.ids.insert(out.ids.end(), target.begin(), target.end());
  return out;
}

Result<std::vector<Encoded>> PromptEncoder::FullAll(const std::vector<Example>& examples) {
  std::vector<Encoded> out;
  out.reserve(examples.size());
  for (size_t i = 0; i < examples.size(); ++i) {
    NAVI_ASSIGN_OR_RETURN(Encoded e, Full(examples[i]));
    e.example = static_cast<int>(i);
    out.push_back(std::move(e));
  }
  return out;
}

Result<std::vector<Encoded>> PromptEncoder::PromptAll(const std::vector<Example>& examples, int reserve) {
  std::vector<Encoded> out;
  out.reserve(examples.size());
  for (size_t i = 0; i < examples.size(); ++i) {
    NAVI_ASSIGN_OR_RETURN(Encoded e, Prompt(examples[i], reserve));
    e.example = static_cast<int>(i);
    out.push_back(std::move(e));
  }
  return out;
}

}  // namespace navidrive::driver
