#include "release/slice.h"

#include "release/navidrive_jsonl.h"
#include "util/file.h"

namespace navidrive::release {

Status SliceWithRecords(const clip::SliceOptions& options, const std::string& navidrive_jsonl,
                        clip::SliceStats* stats) {
  if (!navidrive_jsonl.empty()) {
    // What AtomicFile refuses (a directory, a missing parent) is refused before any slicing.
    NAVI_ASSIGN_OR_RETURN(const auto probe, AtomicFile::Create(navidrive_jsonl));
  }
  NAVI_RETURN_IF_ERROR(clip::RunSlice(options, stats));
  if (navidrive_jsonl.empty()) return Status::Ok();
  ExportOptions records;
  records.clips_path = options.out_path;
  records.out_path = navidrive_jsonl;
  const Status exported = ExportNavidrive(records);
  if (!exported.ok()) {
    // A failed run leaves no output: the clips shard goes with the records it was written for.
    RemoveWrittenOutput(options.out_path);
  }
  return exported;
}

}  // namespace navidrive::release
