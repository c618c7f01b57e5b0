// A deterministic split of row-aligned shards by scene (driver-sft split). Validation holds one of:
// - the first `num_val_scenes` of the clips shard's scenes sorted by name and shuffled with a seed;
// - with folds = K > 0, fold `fold` (0-based) of K: the shuffled scenes cut into K runs of sizes
//   that differ by at most one, so that the K splits score every scene out of fold exactly once;
// - with val_scenes_of, the scenes named in that clips shard (e.g. the scenes a later evaluation
//   scores: training on the rest leaves them unseen).
// Every given shard's rows go to out_dir/train_<name> or out_dir/val_<name>. A row without a scene
// name is refused (it cannot be kept to one side).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "util/status.h"

namespace navidrive::clip {

struct SceneSplitOptions {
  std::vector<std::string> shards;  // the first one is the clips shard (scene_name)
  std::string out_dir;
  int num_val_scenes = 100;
  uint64_t seed = 1;
  int folds = 0;  // > 0: K-fold, validation = fold `fold`
  int fold = 0;
  std::string val_scenes_of;  // a clips shard: its scenes are validation
  Status Check() const;
};

// The 2 x N shards appear together or not at all: a failed or killed run leaves none of them.
// Each part's schema metadata "navidrive.split" says which part it is, the count and the seed.
Status SplitByScene(const SceneSplitOptions& options);

}  // namespace navidrive::clip
