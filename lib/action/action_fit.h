// action-fit's library entry point: clips shard in, actions shard out.
#pragma once

#include <string>
#include <string_view>
#include <utility>

#include "action/fit.h"
#include "util/cli.h"
#include "util/status.h"

namespace navidrive::action {

enum class FitMode { kPaper, kConsistent };
// --mode's choices, in --help order.
inline constexpr std::pair<const char*, FitMode> kFitModes[] = {{"paper", FitMode::kPaper},
                                                                {"consistent", FitMode::kConsistent}};
const char* FitModeName(FitMode mode);
Result<FitMode> ParseFitMode(std::string_view name);

struct ActionFitOptions {
  std::string clips_path;
  std::string out_path;
  FitMode mode = FitMode::kConsistent;
  double lambda_jerk = 0.1;
  double lambda_curvature_rate = 0.1;
  cli::ShardSpec shard;
  // Fail on the first row that cannot be fitted instead of writing it with status invalid_input.
  bool strict = false;
  Status Check() const;

  PaperFitOptions paper() const;
  ConsistentFitOptions consistent() const;
  // The parameters as the JSON object stored in the shard's navidrive.params.
  std::string ParamsJson() const;
};

// Columns added to the declared actions schema, one value per row.
inline constexpr char kColFitStatus[] = "fit_status";  // utf8: FitStatusName
inline constexpr char kColFitDetail[] = "fit_detail";  // utf8: why, or ""
inline constexpr char kColFitAde[] = "fit_ade_m";      // float64, null when invalid: round-trip ADE
inline constexpr char kColFitFinal[] = "fit_final_m";  // float64, null when invalid: error at the last point
// Past actions (FitPaperPast / FitConsistentPast): 3 pairs in paper mode — the released records'
// action_past — and 4 in consistent mode, oldest first; empty when the past fit is invalid.
inline constexpr char kColActionsPast[] = "actions_past";          // list<fixed_size_list<float64, 2>>
inline constexpr char kColPastFitStatus[] = "past_fit_status";     // utf8: FitStatusName
// float64, null when invalid: mean L2 between wp_past and the actions integrated backward from the
// current state (origin, heading 0, current speed), the last action undone first and landing on
// wp_past[3] (see IntegrateBackward). Paper mode's pairs end at wp_past[3], not at the current
// pose, so theirs is far from 0 — as its future round trip is.
inline constexpr char kColPastFitAde[] = "past_fit_ade_m";

// Reads options.clips_path (checked against the declared clips schema), fits every row of the
// --shard part and writes options.out_path atomically. Rows that cannot be fitted get an empty
// action list and status invalid_input with a message (and a warning naming file, row and token);
// no NaN is ever written.
Status RunActionFit(const ActionFitOptions& options);

// `action-fit time`: windows/s of the fit alone. Reads every row of the clips shard into memory,
// then times `repeat` passes of the per-window fit (future and, with past, the past actions too)
// with a steady clock; no output is written. Returns a one-line summary.
struct TimeOptions {
  std::string clips_path;
  FitMode mode = FitMode::kPaper;
  int repeat = 5;
  bool past = false;
  Status Check() const;
};
Result<std::string> RunTime(const TimeOptions& options);

// `action-fit integrate`: actions back to waypoints with the same model, as a predictions shard
// (one candidate per clip) for eval-l2 — the Driver's action-target mode goes through this.
struct IntegrateOptions {
  std::string actions_path;
  std::string clips_path;  // for the current speed; rows must match the actions row for row
  std::string out_path;
  Status Check() const;
};
// Each clip's actions are integrated from the origin, heading 0, v0 = speed_mps. Fewer than 12
// actions (paper mode's 11) are extended by holding the last one, so every candidate has 12
// waypoints; a row without actions gets no candidate.
Status RunIntegrate(const IntegrateOptions& options);

// `action-fit report`: the round-trip error distribution and smoothness of an actions shard.
struct ReportOptions {
  std::string actions_path;
  Status Check() const;
};
Result<std::string> RunReport(const ReportOptions& options);

}  // namespace navidrive::action
