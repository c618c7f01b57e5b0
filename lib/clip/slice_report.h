// What nusc-slice says about a run: the parameters it stamps on the clips shard, and the
// summary it logs at the end (counts of clips, scenes, skips and left-out windows).
#pragma once

#include <string>

#include "clip/slicer.h"

namespace navidrive::clip {

std::string SliceParamsJson(const SliceOptions& o);
void LogSliceSummary(const SliceOptions& o, const SliceStats& stats);

}  // namespace navidrive::clip
