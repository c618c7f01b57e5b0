// Content-addressed stage runs for the make DAGs (pipelines/*.mk). make decides what *may* be
// stale from timestamps; a stage's manifest decides whether it *is*: the stage runs again only
// when the command, the tool binary, or the content of an input changed, or an output is missing
// or was modified — so touching a file reruns nothing, and changing one parameter reruns exactly
// that stage (and, through their changed inputs, the stages downstream).
//
// The manifest (JSON, written atomically after a successful run) records the navidrive version,
// the exact command, the tool's content hash, and the content hashes of inputs and outputs.
#pragma once

#include <string>
#include <vector>

#include "util/status.h"

namespace navidrive::pipeline {

struct StageSpec {
  std::string name;                  // for logs, e.g. "slice"
  std::string manifest_path;
  std::vector<std::string> inputs;   // files or directories (hashed recursively)
  std::vector<std::string> optional_inputs;  // as inputs, but may be absent (recorded as such)
  std::vector<std::string> outputs;  // files or directories the command writes
  std::vector<std::string> command;  // argv; command[0] is resolved on PATH
  bool force = false;
  // Another run of this stage (the same manifest) holds its lock (stage_lock.h): wait for it, or
  // (false: --no-wait) fail at once naming its pid.
  bool wait = true;
  Status Check() const;
};

struct StageResult {
  bool ran = false;
  std::string reason;  // why it ran ("no manifest", "input clips.arrow changed", ...) or "up to date"
  int exit_code = 0;
  double seconds = 0;  // the command's wall time, when it ran
};

// Content hash of a file, or of a directory: its files' relative paths and contents, in order.
Result<std::string> HashPath(const std::string& path);

// Whether the stage is up to date; `reason` says why not.
Result<bool> IsUpToDate(const StageSpec& spec, std::string* reason);

// Runs the stage unless up to date, holding the stage's lock throughout (one run at a time per
// manifest). A failing command leaves no manifest (and its exit code in the result, with an error
// status naming the stage), so the next make run retries it.
Status RunStage(const StageSpec& spec, StageResult* result);

}  // namespace navidrive::pipeline
