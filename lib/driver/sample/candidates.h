// Internal to lib/driver: from a clip's decoded rows to the candidates predict writes — parsed
// into pairs in the model's output space (waypoints, or (a, kappa) actions), with --samples
// replaced by the consensus candidates (consensus.h), written back as target text, and turned
// into the waypoints of the predictions shard.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "driver/sample/consensus.h"
#include "driver/data/dataset.h"
#include "driver/sample/token_pick.h"
#include "driver/data/tokenizer.h"
#include "util/status.h"

namespace navidrive::driver {

// One clip's output row before it is written.
struct ClipCandidates {
  std::vector<std::string> texts;
  std::vector<double> logprobs;
  std::vector<Pairs> parsed;  // output space
  int32_t failures = 0;       // rows that did not finish or parse
  int32_t bound_hits = 0;     // rows with a token redrawn for the step bound (token_pick.h)
  int64_t bound_redraws = 0;  // the tokens redrawn
};

// The rows of one clip: the finished ones that parse, in order; failures counted. keep_text: the
// texts and log-probs too (the written candidates are the rows themselves).
ClipCandidates ParseRows(const DecodeRow* rows, int count, const Tokenizer& tok, Target target, bool keep_text);

// The K candidates --samples makes of the parsed samples: the clusters, or risk selection with
// distances between the waypoints the actions drive at `speed_mps`. With a step bound (> 0), each
// is rounded to the target text's decimals and brought within it (StepBound::Clamp): a mean of
// bounded samples is within it, but a coordinate-wise or geometric median may not be (each
// coordinate of a median's step is within B, the step up to sqrt(2) B).
std::vector<Pairs> SelectCandidates(const std::vector<Pairs>& samples, int k, Selection select, Target target,
                                    double speed_mps, double max_step_m = 0);

// A candidate as the target text (the target's decimals).
std::string CandidateText(const Pairs& candidate, Target target);

// The 12 (a, kappa) pairs of an action target as the waypoints they drive from rest at the
// origin with the clip's current speed.
Pairs ActionsToWaypoints(const Pairs& actions, double speed_mps);

// What the predictions shard stores of a parsed candidate: its waypoints.
Pairs CandidateWaypoints(const Pairs& parsed, Target target, double speed_mps);

}  // namespace navidrive::driver
