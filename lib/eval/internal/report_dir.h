// The report directory appears whole or not at all: eval-l2 writes into a temp directory beside
// --out and renames it into place at the end (util/file.h AtomicDirectory).
#pragma once

#include <memory>
#include <string>

#include "util/file.h"
#include "util/status.h"

namespace navidrive::eval {

// An existing --out is replaced whole, so it must be something eval-l2 wrote: an empty directory
// or one holding only report files (metrics.json, report.json, report.md, per_clip.arrow,
// index.html, *.png, *.glb, and the temps of killed writers). Anything else is refused by name
// (usage error) before any input is read: replacing it would destroy the user's files.
Status CheckReplaceableReportDir(const std::string& out_dir);

// Creates --out's parent directories and the temp directory beside --out.
Result<std::unique_ptr<AtomicDirectory>> CreateReportDir(const std::string& out_dir);

}  // namespace navidrive::eval
