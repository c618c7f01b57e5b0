// The Navigator interface: what navi-gen asks of a backend. Each backend is one file
// (navi/*_navigator.cc) and one entry of the registry (navi/registry.cc); RunNaviGen only loads
// the clips, calls Generate and writes the rows it gets back.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "navi/clip_input.h"
#include "navi/options.h"
#include "util/status.h"

namespace navidrive::navi {

// One row of the reasons shard, as a backend wrote it for one clip.
struct NaviRow {
  std::optional<std::string> text, perception, action, reasoning, raw;
  std::string error;  // why the row has no (complete) reasoning; empty when none
  std::vector<std::optional<std::string>> samples;  // every reply; nullopt for failed samples
  int64_t prompt_tokens = 0, completion_tokens = 0;

  // Takes `reply` as raw and text and splits its sections; a missing section is added to error.
  void SetReply(const std::string& reply);
};

class Navigator {
 public:
  virtual ~Navigator() = default;

  // One row per clip, in the clips' order. What fails for one clip goes into its row's error;
  // an error returned here fails the whole run (nothing is written).
  virtual Result<std::vector<NaviRow>> Generate(const std::vector<ClipInput>& clips, NaviGenStats* stats) = 0;

  // Adds what determines this backend's text to the shard's params (beside "backend" and
  // "command_source"); never where or how fast it ran, so merged --shard parts and reruns
  // elsewhere stay byte-identical.
  virtual void AddParams(nlohmann::json* params) const = 0;

  // False for a backend that writes no text by design (none): a run without text is then no failure.
  virtual bool WritesText() const { return true; }

  // Inputs besides the clips and commands shards, as (name, content hash), for the shard metadata.
  virtual std::vector<std::pair<std::string, std::string>> InputHashes() const { return {}; }
};

}  // namespace navidrive::navi
