#include "driver/dataset.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <random>
#include <set>

#include <nlohmann/json.hpp>

#include "command/command.h"
#include "shard/builder.h"
#include "shard/declared.h"
#include "shard/reader.h"
#include "shard/writer.h"
#include "util/file.h"
#include "util/logging.h"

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

// All values of a utf8 column, across batches.
Result<std::vector<std::string>> ReadStrings(const ShardReader& r, std::string_view column,
                                             std::vector<uint8_t>* valid = nullptr) {
  ASSIGN_OR_RETURN(const int col, r.ColumnIndex(column));
  std::vector<std::string> out;
  out.reserve(r.num_rows());
  for (int b = 0; b < r.num_batches(); ++b) {
    ASSIGN_OR_RETURN(RecordBatch batch, r.ReadBatch(b));
    ASSIGN_OR_RETURN(StringView v, AsString(batch.column(col)));
    for (int64_t i = 0; i < batch.num_rows; ++i) {
      out.emplace_back(v.IsValid(i) ? v[i] : std::string_view());
      if (valid) valid->push_back(v.IsValid(i) ? 1 : 0);
    }
  }
  return out;
}

Status CheckAligned(const std::vector<std::string>& clip_tokens, const std::vector<std::string>& tokens,
                    const std::string& clips_path, const std::string& other_path) {
  if (tokens.size() != clip_tokens.size()) {
    return Status::InvalidData("{} has {} rows but {} has {}: shards of one run must be row-aligned", other_path,
                               tokens.size(), clips_path, clip_tokens.size());
  }
  for (size_t i = 0; i < tokens.size(); ++i) {
    if (tokens[i] != clip_tokens[i]) {
      return Status::InvalidData("row {}: token {} in {} but {} in {}: shards are not row-aligned", i, tokens[i],
                                 other_path, clip_tokens[i], clips_path);
    }
  }
  return Status::Ok();
}

Result<std::unique_ptr<ShardReader>> OpenDeclared(const std::string& path, std::string_view kind) {
  if (path.empty()) return Status::InvalidArgument("the {} shard is required for these options", kind);
  if (!std::filesystem::exists(path)) return Status::NotFound("{} shard {} does not exist", kind, path);
  ASSIGN_OR_RETURN(auto r, ShardReader::Open(path));
  RETURN_IF_ERROR(CheckDeclared(r->schema(), path, kind));
  RETURN_IF_ERROR(CheckNonEmpty(*r, std::string(kind)));
  return r;
}

}  // namespace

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

Result<std::vector<Example>> AssembleExamples(const ShardPaths& paths, const PromptOptions& options,
                                              bool need_target, AssembleStats* stats) {
  AssembleStats local;
  AssembleStats& st = stats ? *stats : local;
  ASSIGN_OR_RETURN(auto clips, OpenDeclared(paths.clips, "clips"));
  ASSIGN_OR_RETURN(std::vector<std::string> tokens, ReadStrings(*clips, "token"));
  ASSIGN_OR_RETURN(std::vector<std::string> scenes, ReadStrings(*clips, "scene_name"));
  {
    std::set<std::string> seen;
    for (size_t i = 0; i < tokens.size(); ++i) {
      if (!seen.insert(tokens[i]).second) {
        return Status::InvalidData("{}: token {} appears twice (row {}): a clips shard is keyed by token",
                                   paths.clips, tokens[i], i);
      }
    }
  }
  const int64_t n = static_cast<int64_t>(tokens.size());
  std::vector<Example> out(n);

  // Numeric columns.
  ASSIGN_OR_RETURN(const int col_past, clips->ColumnIndex("wp_past"));
  ASSIGN_OR_RETURN(const int col_future, clips->ColumnIndex("wp_future"));
  ASSIGN_OR_RETURN(const int col_speed, clips->ColumnIndex("speed_mps"));
  ASSIGN_OR_RETURN(const int col_accel, clips->ColumnIndex("accel_mps2"));
  ASSIGN_OR_RETURN(const int col_yr, clips->ColumnIndex("yaw_rate_rps"));
  const int col_images = clips->schema().FieldIndex("image_paths");
  if (options.image && col_images < 0) {
    return Status::InvalidData("{} has no image_paths column, but --image is on", paths.clips);
  }
  int64_t row = 0;
  for (int b = 0; b < clips->num_batches(); ++b) {
    ASSIGN_OR_RETURN(RecordBatch batch, clips->ReadBatch(b));
    ASSIGN_OR_RETURN(NumericView<double> past, AsFlatFixedSizeList<double>(batch.column(col_past), 3 * kNumPast));
    ASSIGN_OR_RETURN(NumericView<double> fut, AsFlatFixedSizeList<double>(batch.column(col_future), 3 * kNumFuture));
    ASSIGN_OR_RETURN(NumericView<double> speed, AsNumeric<double>(batch.column(col_speed)));
    ASSIGN_OR_RETURN(NumericView<double> accel, AsFlatFixedSizeList<double>(batch.column(col_accel), 2));
    ASSIGN_OR_RETURN(NumericView<double> yr, AsNumeric<double>(batch.column(col_yr)));
    StringView cam;
    if (options.image) {
      ASSIGN_OR_RETURN(FixedSizeListView images, AsFixedSizeList(batch.column(col_images)));
      ASSIGN_OR_RETURN(cam, AsString(*images.child));
      CHECK(images.list_size == 6);
      for (int64_t i = 0; i < batch.num_rows; ++i) {
        const int64_t k = i * 6 + 3;  // CAM_FRONT
        if (!images.IsValid(i) || !cam.IsValid(k) || cam[k].empty()) {
          return Status::InvalidData("{}: row {} (token {}) has no CAM_FRONT image path, but --image is on",
                                     paths.clips, row + i, tokens[row + i]);
        }
        out[row + i].image_path = (std::filesystem::path(paths.dataroot) / std::string(cam[k])).string();
      }
    }
    for (int64_t i = 0; i < batch.num_rows; ++i, ++row) {
      Example& e = out[row];
      e.token = tokens[row];
      e.scene_name = scenes[row];
      const double* p = past.values + i * 3 * kNumPast;
      const double* f = fut.values + i * 3 * kNumFuture;
      const double v = speed[i], ax = accel[2 * i], ay = accel[2 * i + 1], w = yr[i];
      for (double x : {v, ax, ay, w}) {
        if (!std::isfinite(x)) {
          return Status::InvalidData("{}: row {} (token {}) has a non-finite ego state", paths.clips, row, e.token);
        }
      }
      std::copy(f, f + 3 * kNumFuture, e.wp_future.begin());
      e.speed_mps = v;
      std::copy(p, p + 12, e.ego.begin());
      e.ego[12] = v, e.ego[13] = ax, e.ego[14] = ay, e.ego[15] = w;
      e.system = kSystemPrompt;
      std::string u = fmt::format("Ego status: speed {} m/s, yaw rate {} rad/s, acceleration ({}, {}) m/s^2.\n",
                                  Fixed(v, 2), Fixed(w, 2), Fixed(ax, 2), Fixed(ay, 2));
      u += "Past trajectory (x, y, yaw) at 2 Hz: ";
      for (int k = 0; k < kNumPast; ++k) {
        if (k) u += ", ";
        u += "(" + Fixed(p[3 * k], 2) + ", " + Fixed(p[3 * k + 1], 2) + ", " + Fixed(p[3 * k + 2], 2) + ")";
      }
      u += ".\n";
      e.user = std::move(u);
      if (options.target == Target::kWaypoints) e.target = FormatWaypointTarget(f);
    }
  }
  st.rows = n;

  // Commands: the prompt's command line and the MLP's one-hot.
  if (options.command || !paths.commands.empty()) {
    ASSIGN_OR_RETURN(auto cmd, OpenDeclared(paths.commands, "commands"));
    ASSIGN_OR_RETURN(std::vector<std::string> ctok, ReadStrings(*cmd, "token"));
    RETURN_IF_ERROR(CheckAligned(tokens, ctok, paths.clips, paths.commands));
    ASSIGN_OR_RETURN(std::vector<std::string> names, ReadStrings(*cmd, "command"));
    for (int64_t i = 0; i < n; ++i) {
      auto c = command::ParseCommand(names[i]);
      if (!c.ok()) return c.status().WithContext(fmt::format("{}: row {} (token {})", paths.commands, i, tokens[i]));
      out[i].ego[kCommandFeatureBegin + static_cast<int>(*c)] = 1.0;
      if (options.command) out[i].user += "Command: " + std::string(command::CommandName(*c)) + ".\n";
    }
  }
  if (options.reason) {
    ASSIGN_OR_RETURN(auto rs, OpenDeclared(paths.reasons, "reasons"));
    ASSIGN_OR_RETURN(std::vector<std::string> rtok, ReadStrings(*rs, "token"));
    RETURN_IF_ERROR(CheckAligned(tokens, rtok, paths.clips, paths.reasons));
    std::vector<uint8_t> valid;
    ASSIGN_OR_RETURN(std::vector<std::string> texts, ReadStrings(*rs, "text", &valid));
    for (int64_t i = 0; i < n; ++i) {
      if (!valid[i] || texts[i].empty()) ++st.without_reason;
      out[i].reasoning = texts[i];
    }
    if (st.without_reason > 0) {
      log::Warn("{}: {} of {} rows have no reasoning text; their prompts carry none", paths.reasons,
                st.without_reason, n);
    }
  }
  for (Example& e : out) e.user += UserPrompt(options.target);

  if (options.target == Target::kActions && need_target) {
    ASSIGN_OR_RETURN(auto ac, OpenDeclared(paths.actions, "actions"));
    ASSIGN_OR_RETURN(std::vector<std::string> atok, ReadStrings(*ac, "token"));
    RETURN_IF_ERROR(CheckAligned(tokens, atok, paths.clips, paths.actions));
    ASSIGN_OR_RETURN(const int col, ac->ColumnIndex("actions_future"));
    int64_t r = 0;
    for (int b = 0; b < ac->num_batches(); ++b) {
      ASSIGN_OR_RETURN(RecordBatch batch, ac->ReadBatch(b));
      ASSIGN_OR_RETURN(ListView list, AsList(batch.column(col)));
      ASSIGN_OR_RETURN(NumericView<double> pairs, AsFlatFixedSizeList<double>(*list.child, 2));
      for (int64_t i = 0; i < batch.num_rows; ++i, ++r) {
        if (!list.IsValid(i) || list.size(i) == 0) continue;
        // Paper-mode fits have 11 pairs: hold the last one, as `action-fit integrate` does.
        double a[2 * kNumFuture];
        for (int k = 0; k < kNumFuture; ++k) {
          const int64_t src = list.begin(i) + std::min<int64_t>(k, list.size(i) - 1);
          a[2 * k] = pairs[2 * src];
          a[2 * k + 1] = pairs[2 * src + 1];
        }
        out[r].target = FormatActionTarget(a);
      }
    }
    std::vector<Example> kept;
    for (Example& e : out) {
      if (e.target.empty()) {
        ++st.without_actions;
      } else {
        kept.push_back(std::move(e));
      }
    }
    if (st.without_actions > 0) {
      log::Warn("{}: {} rows have no actions and are left out of training", paths.actions, st.without_actions);
    }
    if (kept.empty()) return Status::InvalidData("{}: no row has actions", paths.actions);
    out = std::move(kept);
  }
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

bool SplitOptions::Check(std::string* why) const {
  if (shards.empty()) return *why = "at least the clips shard is required", false;
  if (out_dir.empty()) return *why = "--out-dir is required", false;
  if (num_val_scenes < 1) return *why = "--val-scenes must be >= 1", false;
  return true;
}

Status SplitByScene(const SplitOptions& options) {
  std::string why;
  if (!options.Check(&why)) return Status::InvalidArgument("{}", why);
  ASSIGN_OR_RETURN(auto clips, OpenDeclared(options.shards[0], "clips"));
  ASSIGN_OR_RETURN(std::vector<std::string> tokens, ReadStrings(*clips, "token"));
  ASSIGN_OR_RETURN(std::vector<std::string> scenes, ReadStrings(*clips, "scene_name"));
  const std::set<std::string> scene_set(scenes.begin(), scenes.end());
  std::vector<std::string> names(scene_set.begin(), scene_set.end());
  if (static_cast<int>(names.size()) <= options.num_val_scenes) {
    return Status::InvalidArgument("{} has {} scenes; cannot hold out {}", options.shards[0], names.size(),
                                   options.num_val_scenes);
  }
  std::mt19937_64 rng(options.seed);
  for (size_t i = names.size() - 1; i > 0; --i) std::swap(names[i], names[rng() % (i + 1)]);
  const std::set<std::string> val(names.begin(), names.begin() + options.num_val_scenes);
  std::filesystem::create_directories(options.out_dir);
  for (const std::string& path : options.shards) {
    ASSIGN_OR_RETURN(auto r, ShardReader::Open(path));
    ASSIGN_OR_RETURN(std::vector<std::string> t, ReadStrings(*r, "token"));
    RETURN_IF_ERROR(CheckAligned(tokens, t, options.shards[0], path));
    const std::string base = std::filesystem::path(path).filename().string();
    for (const bool is_val : {false, true}) {
      Schema schema = r->schema();
      schema.SetMetadata("navidrive.split", fmt::format(R"({{"part":"{}","val_scenes":{},"seed":{}}})",
                                                         is_val ? "val" : "train", options.num_val_scenes,
                                                         options.seed));
      const std::string out = (std::filesystem::path(options.out_dir) / ((is_val ? "val_" : "train_") + base)).string();
      ASSIGN_OR_RETURN(auto w, ShardWriter::Open(out, schema));
      int64_t base_row = 0;
      for (int b = 0; b < r->num_batches(); ++b) {
        ASSIGN_OR_RETURN(RecordBatch batch, r->ReadBatch(b));
        // A scene's rows are contiguous: copy runs, not rows.
        for (int64_t i = 0; i < batch.num_rows;) {
          const bool in = (val.count(scenes[base_row + i]) > 0) == is_val;
          int64_t j = i + 1;
          while (j < batch.num_rows && ((val.count(scenes[base_row + j]) > 0) == is_val) == in) ++j;
          if (in) {
            for (int c = 0; c < w->builder().num_columns(); ++c) {
              RETURN_IF_ERROR(AppendSlice(batch.column(c), i, j, &w->builder().column(c)));
            }
            RETURN_IF_ERROR(w->EndRows(j - i));
          }
          i = j;
        }
        base_row += batch.num_rows;
      }
      RETURN_IF_ERROR(w->Finish());
      log::Info("wrote {} rows to {}", w->rows_written(), out);
    }
  }
  return Status::Ok();
}

}  // namespace navidrive::driver
