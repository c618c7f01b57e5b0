// One run at a time per stage manifest: navi-stage holds an exclusive flock on `<manifest>.lock`
// from its up-to-date check until its manifest is written, so two runs on one output (a parallel
// make with a mistake in it) cannot leave a manifest that describes the other run's bytes. The
// lock file holds the holder's pid and is removed when it is released (no file is left beside the
// outputs).
#pragma once

#include <memory>
#include <string>

#include "util/status.h"

namespace navidrive::pipeline {

class StageLock {
 public:
  // Waits for another holder (saying so with its pid), or with wait = false fails at once naming
  // it (kAborted).
  static Result<std::unique_ptr<StageLock>> Acquire(const std::string& manifest_path, const std::string& stage,
                                                    bool wait);
  ~StageLock();
  StageLock(const StageLock&) = delete;
  StageLock& operator=(const StageLock&) = delete;

  static std::string LockPath(const std::string& manifest_path) { return manifest_path + ".lock"; }

 private:
  StageLock() = default;
  std::string path_;
  int fd_ = -1;
};

}  // namespace navidrive::pipeline
