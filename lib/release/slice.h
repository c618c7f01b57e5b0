// nusc-slice with --navidrive-jsonl: the clips shard, then the same clips in the released record
// layout, written by ExportNavidrive from the shard just written (one writer of the records, the
// command from the endpoint rule as export-navidrive without a commands shard).
#pragma once

#include <string>

#include "clip/slicer.h"
#include "util/status.h"

namespace navidrive::release {

// `navidrive_jsonl` empty: the slice alone. Its path is checked before slicing, so a records path
// that cannot be written leaves no clips shard behind.
Status SliceWithRecords(const clip::SliceOptions& options, const std::string& navidrive_jsonl,
                        clip::SliceStats* stats = nullptr);

}  // namespace navidrive::release
