// --backend none: no Navigator. Every clip's row has a null text and no error: the reasons shard
// of clips that have no reasoning, so that they can join clips that do in one training set (a
// shard cat --union of both shards' clips, commands, actions and reasons, then train --reason,
// e.g. with --reason-dropout: one Driver over the traj-train scenes and the records together).
#include "navi/internal/navigators.h"
#include "util/logging.h"

namespace navidrive::navi::internal {
namespace {

class NoneNavigator final : public Navigator {
 public:
  Result<std::vector<NaviRow>> Generate(const std::vector<ClipInput>& clips, NaviGenStats*) override {
    log::Info("backend none: {} rows without reasoning (null text, no error)", clips.size());
    return std::vector<NaviRow>(clips.size());
  }

  void AddParams(nlohmann::json*) const override {}

  bool WritesText() const override { return false; }
};

}  // namespace

Status CheckNoneOptions(const NaviGenOptions&) { return Status::Ok(); }

Result<std::unique_ptr<Navigator>> CreateNoneNavigator(const NaviGenOptions&) {
  return std::unique_ptr<Navigator>(std::make_unique<NoneNavigator>());
}

}  // namespace navidrive::navi::internal
