// The backends' registry hooks, for navi/registry.cc only: everything else reaches a backend
// through its registry entry.
#pragma once

#include <memory>

#include "navi/navigator.h"
#include "navi/options.h"
#include "util/status.h"

namespace CLI {
class App;
}  // namespace CLI

namespace navidrive::navi::internal {

// grounded_navigator.cc
Status CheckGroundedOptions(const NaviGenOptions& options);
Result<std::unique_ptr<Navigator>> CreateGroundedNavigator(const NaviGenOptions& options);

// replay_navigator.cc
Status CheckReplayOptions(const NaviGenOptions& options);
void AddReplayFlags(CLI::App* app, NaviGenOptions* options);
Result<std::unique_ptr<Navigator>> CreateReplayNavigator(const NaviGenOptions& options);

// openai_navigator.cc
Status CheckOpenAiOptions(const NaviGenOptions& options);
void AddOpenAiFlags(CLI::App* app, NaviGenOptions* options);
Result<std::unique_ptr<Navigator>> CreateOpenAiNavigator(const NaviGenOptions& options);

// none_navigator.cc
Status CheckNoneOptions(const NaviGenOptions& options);
Result<std::unique_ptr<Navigator>> CreateNoneNavigator(const NaviGenOptions& options);

}  // namespace navidrive::navi::internal
