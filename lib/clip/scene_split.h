// A deterministic split of row-aligned shards by scene: the clips shard's scenes sorted by name,
// shuffled with a seed, the first `num_val_scenes` to validation. Every given shard's rows go to
// out_dir/train_<name> or out_dir/val_<name> (driver-sft split).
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
  Status Check() const;
};

// The 2 x N shards appear together or not at all: a failed or killed run leaves none of them.
// Each part's schema metadata "navidrive.split" says which part it is, the count and the seed.
Status SplitByScene(const SceneSplitOptions& options);

}  // namespace navidrive::clip
