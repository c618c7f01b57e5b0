// Internal to lib/driver: from a clip's decoded rows to the candidates predict writes — parsed
// into pairs in the model's output space (waypoints, or (a, kappa) actions), with --samples
// replaced by the consensus candidates (consensus.h), written back as target text, and turned
// into the waypoints of the predictions shard.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "driver/consensus.h"
#include "driver/dataset.h"
#include "driver/internal/token_pick.h"
#include "driver/tokenizer.h"
#include "util/status.h"

namespace navidrive::driver {

// One clip's output row before it is written.
struct ClipCandidates {
  std::vector<std::string> texts;
  std::vector<double> logprobs;
  std::vector<Pairs> parsed;  // output space
  int32_t failures = 0;       // rows that did not finish or parse
};

// The rows of one clip: the finished ones that parse, in order; failures counted. keep_text: the
// texts and log-probs too (the written candidates are the rows themselves).
ClipCandidates ParseRows(const DecodeRow* rows, int count, const Tokenizer& tok, Target target, bool keep_text);

// The K candidates --samples makes of the parsed samples: the clusters, or risk selection with
// distances between the waypoints the actions drive at `speed_mps`.
std::vector<Pairs> SelectCandidates(const std::vector<Pairs>& samples, int k, Selection select, Target target,
                                    double speed_mps);

// A candidate as the target text (the target's decimals).
std::string CandidateText(const Pairs& candidate, Target target);

// The 12 (a, kappa) pairs of an action target as the waypoints they drive from rest at the
// origin with the clip's current speed.
Pairs ActionsToWaypoints(const Pairs& actions, double speed_mps);

// What the predictions shard stores of a parsed candidate: its waypoints.
Pairs CandidateWaypoints(const Pairs& parsed, Target target, double speed_mps);

}  // namespace navidrive::driver
