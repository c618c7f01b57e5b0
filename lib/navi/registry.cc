#include "navi/registry.h"

#include <array>

#include "navi/internal/navigators.h"

namespace navidrive::navi {
namespace {

constexpr std::array<NavigatorEntry, 4> kNavigators = {{
    {Backend::kGrounded, "grounded",
     "deterministic text from the clip's annotations and ego state, no GPU (the default)",
     internal::CheckGroundedOptions, nullptr, internal::CreateGroundedNavigator},
    {Backend::kReplay, "replay", "the paper's released reasoning (--replay F.jsonl), matched by sample token",
     internal::CheckReplayOptions, internal::AddReplayFlags, internal::CreateReplayNavigator},
    {Backend::kOpenAi, "openai",
     "any OpenAI-compatible chat completions server (--endpoint URL --model M: vLLM, SGLang, llama.cpp, Ollama, "
     "LM Studio, hosted), resumable through a reply cache",
     internal::CheckOpenAiOptions, internal::AddOpenAiFlags, internal::CreateOpenAiNavigator},
    {Backend::kNone, "none",
     "no Navigator: a null text on every row, no error (clips without reasoning, to join clips with it in one "
     "training set)",
     internal::CheckNoneOptions, nullptr, internal::CreateNoneNavigator},
}};

}  // namespace

std::span<const NavigatorEntry> Navigators() { return kNavigators; }

const NavigatorEntry& NavigatorFor(Backend backend) {
  for (const NavigatorEntry& e : kNavigators) {
    if (e.backend == backend) return e;
  }
  NAVI_CHECK_MSG(false, "a Backend without a registry entry");
  return kNavigators[0];
}

Result<Backend> ParseBackend(std::string_view name) {
  for (const NavigatorEntry& e : kNavigators) {
    if (e.name == name) return e.backend;
  }
  return Status::InvalidArgument("--backend '{}': expected {}", name, BackendNameList());
}

std::string_view BackendName(Backend backend) { return NavigatorFor(backend).name; }

std::string BackendNameList() {
  std::string out;
  for (size_t i = 0; i < kNavigators.size(); ++i) {
    if (i > 0) out += i + 1 == kNavigators.size() ? " or " : ", ";
    out += kNavigators[i].name;
  }
  return out;
}

}  // namespace navidrive::navi
