#include "driver/data/dataset.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <map>
#include <numeric>
#include <set>

#include <nlohmann/json.hpp>

#include "clip/plausibility.h"
#include "clip/clips_shard.h"
#include "clip/row_shards.h"
#include "command/command.h"
#include "command/commands_shard.h"
#include "shard/builder.h"
#include "shard/declared.h"
#include "shard/reader.h"
#include "shard/writer.h"
#include "util/file.h"
#include "util/logging.h"
#include "util/rng.h"

namespace navidrive::driver {

using namespace navidrive::shard;

const char* TargetName(Target t) { return t == Target::kActions ? "actions" : "waypoints"; }

Result<Target> ParseTarget(std::string_view name) {
  if (name == "waypoints") return Target::kWaypoints;
  if (name == "actions") return Target::kActions;
  return Status::InvalidArgument("--target '{}': expected waypoints or actions", name);
}

namespace {

constexpr char kSystemPrompt[] =
    "You are the Driver of an autonomous vehicle. Plan the ego trajectory for the next 6 seconds.";

// "-0.00" would read back as 0 but looks odd in a corpus; print it as "0.00".
std::string Fixed(double v, int decimals) {
  std::string s = fmt::format("{:.{}f}", v, decimals);
  if (s.find_first_not_of("-0.") == std::string::npos && s[0] == '-') s.erase(0, 1);
  return s;
}

std::string UserPrompt(Target target) {
  return target == Target::kActions
             ? "Output the 12 future actions (acceleration, curvature) at 2 Hz."
             : "Output the 12 future waypoints (x, y) in meters at 2 Hz, x forward, y left.";
}

Status CheckNonEmpty(const ShardReader& r, const std::string& what) {
  if (r.num_rows() == 0) return Status::InvalidData("{} shard {} has no rows", what, r.path());
  return Status::Ok();
}

Status CheckShardPath(const std::string& path, std::string_view kind) {
  if (path.empty()) return Status::InvalidArgument("the {} shard is required for these options", kind);
  if (!std::filesystem::exists(path)) return Status::NotFound("{} shard {} does not exist", kind, path);
  return Status::Ok();
}

Result<std::unique_ptr<ShardReader>> OpenDeclared(const std::string& path, std::string_view kind) {
  NAVI_RETURN_IF_ERROR(CheckShardPath(path, kind));
  NAVI_ASSIGN_OR_RETURN(auto r, ShardReader::Open(path));
  NAVI_RETURN_IF_ERROR(CheckDeclared(r->schema(), path, kind));
  NAVI_RETURN_IF_ERROR(CheckNonEmpty(*r, std::string(kind)));
  return r;
}

}  // namespace

const char* ReasonFromName(ReasonFrom r) { return r == ReasonFrom::kOtherScene ? "other-scene" : "own"; }

Result<ReasonFrom> ParseReasonFrom(std::string_view name) {
  if (name == "own") return ReasonFrom::kOwn;
  if (name == "other-scene") return ReasonFrom::kOtherScene;
  return Status::InvalidArgument("--reason-from must be own or other-scene, not '{}'", name);
}

Status MoveReasonsToOtherScenes(std::vector<Example>* examples) {
  std::vector<Example>& ex = *examples;
  const size_t n = ex.size();
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return ex[a].scene_name < ex[b].scene_name; });
  std::map<std::string, size_t> rows_of;
  for (const Example& e : ex) ++rows_of[e.scene_name];
  size_t largest = 0;
  std::string largest_scene;
  for (const auto& [scene, count] : rows_of) {
    if (count > largest) largest = count, largest_scene = scene;
  }
  if (n > 0 && 2 * largest > n) {
    return Status::InvalidArgument(
        "--reason-from other-scene: scene '{}' holds {} of the {} rows, more than half: its clips cannot all take "
        "another scene's reasoning",
        largest_scene, largest, n);
  }
  std::vector<std::string> moved(n);
  for (size_t k = 0; k < n; ++k) moved[order[k]] = ex[order[(k + largest) % n]].reasoning;
  for (size_t i = 0; i < n; ++i) ex[i].reasoning = std::move(moved[i]);
  return Status::Ok();
}

int64_t DropReasons(std::vector<Example>* examples, double p, uint64_t seed) {
  int64_t dropped = 0;
  for (size_t i = 0; i < examples->size(); ++i) {
    Example& e = (*examples)[i];
    Rng rng(Rng::Mix(seed * 0x9E3779B97F4A7C15ull + i + 0xD50F));
    if (!e.reasoning.empty() && rng.Chance(p)) e.reasoning.clear(), ++dropped;
  }
  return dropped;
}

std::string UserMessage(const Example& e) {
  if (e.reasoning.empty()) return e.user;
  return "Navigator reasoning:\n" + e.reasoning + "\n" + e.user;
}

std::string FormatWaypointTarget(const double* wp) {
  std::string s;
  for (int i = 0; i < kNumFuture; ++i) {
    if (i) s += ", ";
    s += "(" + Fixed(wp[3 * i], 2) + ", " + Fixed(wp[3 * i + 1], 2) + ")";
  }
  return s;
}

std::string FormatActionTarget(const double* a) {
  std::string s;
  for (int i = 0; i < kNumFuture; ++i) {
    if (i) s += ", ";
    s += "(" + Fixed(a[2 * i], 2) + ", " + Fixed(a[2 * i + 1], 3) + ")";
  }
  return s;
}

namespace {

Status CheckUniqueTokens(const std::vector<std::string>& tokens, const std::string& path) {
  std::set<std::string> seen;
  for (size_t i = 0; i < tokens.size(); ++i) {
    if (!seen.insert(tokens[i]).second) {
      return Status::InvalidData("{}: token {} appears twice (row {}): a clips shard is keyed by token", path, tokens[i],
                                 i);
    }
  }
  return Status::Ok();
}

std::string EgoStatusLine(const double* past, double v, double ax, double ay, double w) {
  std::string u = fmt::format("Ego status: speed {} m/s, yaw rate {} rad/s, acceleration ({}, {}) m/s^2.\n", Fixed(v, 2),
                              Fixed(w, 2), Fixed(ax, 2), Fixed(ay, 2));
  u += "Past trajectory (x, y, yaw) at 2 Hz: ";
  for (int k = 0; k < kNumPast; ++k) {
    if (k) u += ", ";
    u += "(" + Fixed(past[3 * k], 2) + ", " + Fixed(past[3 * k + 1], 2) + ", " + Fixed(past[3 * k + 2], 2) + ")";
  }
  return u + ".\n";
}

// Waypoints are metres from the current pose: one farther than any map spans is a corrupt value,
// and printed into the prompt it would only surface later as an over-long sequence.
constexpr double kMaxAbsWaypoint = 1e6;

Status CheckWaypoints(const double* values, int n, const char* column, const std::string& path, int64_t row,
                      const std::string& token) {
  for (int k = 0; k < n; ++k) {
    if (!(std::fabs(values[k]) <= kMaxAbsWaypoint)) {
      return Status::InvalidData("{}: row {} (token {}): {} value {} is not finite or beyond {:g} m", path, row, token,
                                 column, values[k], kMaxAbsWaypoint);
    }
  }
  return Status::Ok();
}

// The example of clip i of the batch: ego inputs, the prompt's ego lines and the waypoint target.
Status ClipExample(const clip::ClipsBatch& b, int64_t i, const std::string& path, const PromptOptions& options,
                   Example* e) {
  e->token = std::string(b.token[i]);
  e->scene_name = std::string(b.scene_name[i]);
  const double* p = b.wp_past.row(i);
  const double* f = b.wp_future.row(i);
  const double v = b.speed_mps[i], ax = b.accel_mps2.at(i, 0), ay = b.accel_mps2.at(i, 1), w = b.yaw_rate_rps[i];
  for (double x : {v, ax, ay, w}) {
    if (!std::isfinite(x)) {
      return Status::InvalidData("{}: row {} (token {}) has a non-finite ego state", path, b.first_row + i, e->token);
    }
  }
  if (const std::string why = clip::ImplausibleEgoState(v, ax, ay, clip::PlausibilityBounds{}); !why.empty()) {
    return Status::InvalidData("{}: row {} (token {}): {}", path, b.first_row + i, e->token, why);
  }
  NAVI_RETURN_IF_ERROR(CheckWaypoints(p, clip::kPastWidth, "wp_past", path, b.first_row + i, e->token));
  NAVI_RETURN_IF_ERROR(CheckWaypoints(f, clip::kFutureWidth, "wp_future", path, b.first_row + i, e->token));
  std::copy(f, f + clip::kFutureWidth, e->wp_future.begin());
  e->speed_mps = v;
  std::copy(p, p + clip::kPastWidth, e->ego.begin());
  e->ego[12] = v, e->ego[13] = ax, e->ego[14] = ay, e->ego[15] = w;
  e->system = kSystemPrompt;
  e->user = EgoStatusLine(p, v, ax, ay, w);
  if (options.target == Target::kWaypoints) e->target = FormatWaypointTarget(f);
  return Status::Ok();
}

// The CAM_FRONT image of every row of the batch (checked first, as a missing one fails the run).
Status FrontImages(const clip::ClipsBatch& b, const ShardPaths& paths, const std::vector<std::string>& tokens,
                   std::vector<Example>* out) {
  for (int64_t i = 0; i < b.num_rows; ++i) {
    const int64_t row = b.first_row + i;
    const auto cam = b.image_paths->camera(i, clip::kCamFront);
    if (!cam || cam->empty()) {
      return Status::InvalidData("{}: row {} (token {}) has no CAM_FRONT image path, but --image is on", paths.clips,
                                 row, tokens[row]);
    }
    (*out)[row].image_path = (std::filesystem::path(paths.dataroot) / std::string(*cam)).string();
  }
  return Status::Ok();
}

Result<std::vector<Example>> ClipExamples(const ShardPaths& paths, const PromptOptions& options) {
  NAVI_RETURN_IF_ERROR(CheckShardPath(paths.clips, "clips"));
  NAVI_ASSIGN_OR_RETURN(auto clips, clip::ClipsReader::Open(paths.clips));
  if (clips->num_rows() == 0) return Status::InvalidData("clips shard {} has no rows", paths.clips);
  NAVI_ASSIGN_OR_RETURN(const std::vector<std::string> tokens, clips->ReadTokens());
  NAVI_RETURN_IF_ERROR(CheckUniqueTokens(tokens, paths.clips));
  if (options.image && !clips->has(clip::ClipsColumn::kImagePaths)) {
    return Status::InvalidData("{} has no image_paths column, but --image is on", paths.clips);
  }
  std::vector<Example> out(tokens.size());
  for (int b = 0; b < clips->num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(clip::ClipsBatch batch, clips->ReadBatch(b));
    if (options.image) NAVI_RETURN_IF_ERROR(FrontImages(batch, paths, tokens, &out));
    for (int64_t i = 0; i < batch.num_rows; ++i) {
      NAVI_RETURN_IF_ERROR(ClipExample(batch, i, paths.clips, options, &out[batch.first_row + i]));
    }
  }
  return out;
}

// The clips' tokens, which every shard beside them must repeat row for row.
std::vector<std::string> TokensOf(const std::vector<Example>& examples) {
  std::vector<std::string> tokens;
  for (const Example& e : examples) tokens.push_back(e.token);
  return tokens;
}

// The prompt's command line and the MLP's one-hot.
Status AddCommands(const ShardPaths& paths, const PromptOptions& options, std::vector<Example>* out) {
  NAVI_RETURN_IF_ERROR(CheckShardPath(paths.commands, "commands"));
  NAVI_ASSIGN_OR_RETURN(const command::CommandRows rows, command::ReadCommands(paths.commands));
  const std::vector<std::optional<std::string>> tokens(rows.tokens.begin(), rows.tokens.end());
  NAVI_RETURN_IF_ERROR(clip::CheckRowAligned(TokensOf(*out), paths.clips, tokens, paths.commands));
  for (size_t i = 0; i < out->size(); ++i) {
    Example& e = (*out)[i];
    const command::Command c = rows.commands[i];
    e.ego[kCommandFeatureBegin + static_cast<int>(c)] = 1.0;
    if (options.command) e.user += "Command: " + std::string(command::CommandName(c)) + ".\n";
  }
  return Status::Ok();
}

Status AddReasons(const ShardPaths& paths, std::vector<Example>* out, AssembleStats* st) {
  NAVI_RETURN_IF_ERROR(CheckShardPath(paths.reasons, "reasons"));
  NAVI_ASSIGN_OR_RETURN(const clip::ReasonRows rows, clip::ReadReasons(paths.reasons));
  NAVI_RETURN_IF_ERROR(clip::CheckRowAligned(TokensOf(*out), paths.clips, rows.text.tokens, paths.reasons));
  const auto& values = rows.text.values;
  for (size_t i = 0; i < out->size(); ++i) {
    if (!values[i] || values[i]->empty()) ++st->without_reason;
    (*out)[i].reasoning = values[i].value_or("");
  }
  if (st->without_reason > 0) {
    log::Warn("{}: {} of {} rows have no reasoning text; their prompts carry none", paths.reasons, st->without_reason,
              out->size());
  }
  return Status::Ok();
}

// Paper-mode fits have 11 pairs: the last one is held, as `action-fit integrate` does.
std::string HeldActionTarget(const std::vector<std::array<double, 2>>& pairs) {
  double a[2 * kNumFuture];
  for (int k = 0; k < kNumFuture; ++k) {
    const size_t src = std::min(static_cast<size_t>(k), pairs.size() - 1);
    a[2 * k] = pairs[src][0];
    a[2 * k + 1] = pairs[src][1];
  }
  return FormatActionTarget(a);
}

// The action targets; rows without actions are left out.
Status AddActionTargets(const ShardPaths& paths, std::vector<Example>* out, AssembleStats* st) {
  // The Result itself, not .status() of it: NAVI_RETURN_IF_ERROR keeps its argument alive, not the
  // temporary a reference into it would point at (the message was garbage).
  NAVI_RETURN_IF_ERROR(OpenDeclared(paths.actions, "actions"));
  NAVI_ASSIGN_OR_RETURN(clip::ActionRows actions, clip::ReadActions(paths.actions));
  std::vector<std::string> clip_tokens;
  for (const Example& e : *out) clip_tokens.push_back(e.token);
  NAVI_RETURN_IF_ERROR(clip::CheckRowAligned(clip_tokens, paths.clips, actions.tokens, paths.actions));
  for (size_t r = 0; r < actions.pairs.size(); ++r) {
    if (!actions.pairs[r].empty()) (*out)[r].target = HeldActionTarget(actions.pairs[r]);
  }
  std::vector<Example> kept;
  for (Example& e : *out) {
    if (e.target.empty()) {
      ++st->without_actions;
    } else {
      kept.push_back(std::move(e));
    }
  }
  if (st->without_actions > 0) {
    log::Warn("{}: {} rows have no actions and are left out of training", paths.actions, st->without_actions);
  }
  if (kept.empty()) return Status::InvalidData("{}: no row has actions", paths.actions);
  *out = std::move(kept);
  return Status::Ok();
}

}  // namespace

Result<std::vector<Example>> AssembleExamples(const ShardPaths& paths, const PromptOptions& options,
                                              bool need_target, AssembleStats* stats) {
  AssembleStats local;
  AssembleStats& st = stats ? *stats : local;
  NAVI_ASSIGN_OR_RETURN(std::vector<Example> out, ClipExamples(paths, options));
  st.rows = static_cast<int64_t>(out.size());
  if (options.command || !paths.commands.empty()) NAVI_RETURN_IF_ERROR(AddCommands(paths, options, &out));
  if (options.reason) NAVI_RETURN_IF_ERROR(AddReasons(paths, &out, &st));
  if (options.reason && options.reason_from == ReasonFrom::kOtherScene) NAVI_RETURN_IF_ERROR(MoveReasonsToOtherScenes(&out));
  for (Example& e : out) e.user += UserPrompt(options.target);
  if (options.target == Target::kActions && need_target) NAVI_RETURN_IF_ERROR(AddActionTargets(paths, &out, &st));
  return out;
}

Status WriteChatJsonl(const std::vector<Example>& examples, const std::string& path) {
  std::string text;
  for (const Example& e : examples) {
    nlohmann::ordered_json j;
    j["id"] = e.token;
    j["messages"] = nlohmann::json::array({{{"role", "system"}, {"content", e.system}},
                                           {{"role", "user"}, {"content", UserMessage(e)}},
                                           {{"role", "assistant"}, {"content", e.target}}});
    j["images"] = nlohmann::json::array();
    if (!e.image_path.empty()) j["images"].push_back(e.image_path);
    text += j.dump() + "\n";
  }
  return WriteFileAtomic(path, text);
}

}  // namespace navidrive::driver
