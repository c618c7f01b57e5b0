// command-labeler: clips shard -> commands shard (token, command), one row per clip, same order.
#pragma once

#include <array>
#include <string>

#include "command/command.h"
#include "util/status.h"

namespace navidrive::command {

enum class Source { kEndpoint, kPastHeading };
Result<Source> ParseSource(std::string_view text);  // "endpoint" | "past-heading"
std::string_view SourceName(Source s);

struct LabelerOptions {
  std::string clips_path;
  std::string out_path;
  Source source = Source::kEndpoint;
  Thresholds thresholds;
  Status Check() const;
};

struct LabelerStats {
  int64_t rows = 0;
  std::array<int64_t, kNumCommands> histogram{};
};

// Writes the commands shard atomically and logs the class histogram to stderr.
Status RunLabeler(const LabelerOptions& options, LabelerStats* stats = nullptr);

// "Keep_Straight  83 (42.6 %)" lines.
std::string FormatHistogram(const std::array<int64_t, kNumCommands>& histogram);

}  // namespace navidrive::command
