// The Navigator backends, one entry each: the name navi-gen's --backend takes, its help line, its
// own flags and option checks, and its factory. The CLI, the shard's params metadata and every
// error message that lists the backends read this table, so a new backend is one file with one
// entry here (navi/registry.cc) and nothing else.
#pragma once

#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "navi/navigator.h"
#include "navi/options.h"
#include "util/status.h"

namespace CLI {
class App;
}  // namespace CLI

namespace navidrive::navi {

struct NavigatorEntry {
  Backend backend;
  std::string_view name;  // the --backend value, the shard's "backend" param and column
  std::string_view help;  // one line for navi-gen --help
  // Checks the options only this backend reads.
  Status (*check)(const NaviGenOptions& options);
  // Binds this backend's own flags to `app`; nullptr when it has none.
  void (*add_flags)(CLI::App* app, NaviGenOptions* options);
  // Called once per run, after the clips are loaded; loads what the backend needs (prompt
  // templates, the replay file) so that Generate only generates.
  Result<std::unique_ptr<Navigator>> (*create)(const NaviGenOptions& options);
};

// In --help order.
std::span<const NavigatorEntry> Navigators();
const NavigatorEntry& NavigatorFor(Backend backend);

// "grounded" -> Backend::kGrounded; an unknown name is a usage error naming the known ones.
Result<Backend> ParseBackend(std::string_view name);
std::string_view BackendName(Backend backend);
// "grounded, replay, openai or none".
std::string BackendNameList();

}  // namespace navidrive::navi
