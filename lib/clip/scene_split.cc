#include "clip/scene_split.h"

#include <filesystem>
#include <set>

#include <nlohmann/json.hpp>

#include "clip/clips_shard.h"
#include "clip/row_shards.h"
#include "shard/builder.h"
#include "shard/reader.h"
#include "shard/writer.h"
#include "util/file.h"
#include "util/logging.h"
#include "util/rng.h"

namespace navidrive::clip {

using namespace navidrive::shard;

namespace {

// Every row's token and scene name.
Status ReadClipKeys(const std::string& path, std::vector<std::string>* tokens, std::vector<std::string>* scenes) {
  if (!std::filesystem::exists(path)) return Status::NotFound("clips shard {} does not exist", path);
  NAVI_ASSIGN_OR_RETURN(auto clips, ClipsReader::Open(path));
  if (clips->num_rows() == 0) return Status::InvalidData("clips shard {} has no rows", path);
  for (int b = 0; b < clips->num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(ClipsBatch batch, clips->ReadBatch(b));
    for (int64_t i = 0; i < batch.num_rows; ++i) {
      tokens->emplace_back(batch.token[i]);
      scenes->emplace_back(batch.scene_name[i]);
    }
  }
  return Status::Ok();
}

// The scenes named in the clips shard `path`.
Result<std::set<std::string>> ScenesOf(const std::string& path) {
  std::vector<std::string> tokens, scenes;
  NAVI_RETURN_IF_ERROR(ReadClipKeys(path, &tokens, &scenes).WithContext("--val-scenes-of"));
  return std::set<std::string>(scenes.begin(), scenes.end());
}

// The scenes held out: those of --val-scenes-of, or of the scenes sorted by name and shuffled with
// the seed (util/rng.h), the first `count` or fold `fold` of `folds`.
Result<std::set<std::string>> ValScenes(const std::vector<std::string>& scenes, const SceneSplitOptions& o) {
  const std::set<std::string> scene_set(scenes.begin(), scenes.end());
  if (!o.val_scenes_of.empty()) {
    NAVI_ASSIGN_OR_RETURN(std::set<std::string> named, ScenesOf(o.val_scenes_of));
    std::set<std::string> val;
    for (const std::string& s : named) {
      if (scene_set.count(s) > 0) val.insert(s);
    }
    if (val.empty()) {
      return Status::InvalidArgument("none of the {} scenes of {} is in {}", named.size(), o.val_scenes_of, o.shards[0]);
    }
    return val;
  }
  std::vector<std::string> names(scene_set.begin(), scene_set.end());
  const size_t n = names.size();
  if (o.folds > 0 && static_cast<size_t>(o.folds) > n) {
    return Status::InvalidArgument("{} has {} scenes; cannot cut {} folds", o.shards[0], n, o.folds);
  }
  if (o.folds == 0 && static_cast<int>(n) <= o.num_val_scenes) {
    return Status::InvalidArgument("{} has {} scenes; cannot hold out {}", o.shards[0], n, o.num_val_scenes);
  }
  Rng rng(Rng::Mix(o.seed));
  rng.Shuffle(std::span<std::string>(names));
  const size_t begin = o.folds > 0 ? n * o.fold / o.folds : 0;
  const size_t end = o.folds > 0 ? n * (o.fold + 1) / o.folds : static_cast<size_t>(o.num_val_scenes);
  return std::set<std::string>(names.begin() + begin, names.begin() + end);
}

// A row without a scene could land on either side of any split.
Status CheckScenesNamed(const std::vector<std::string>& tokens, const std::vector<std::string>& scenes,
                        const std::string& path) {
  for (size_t i = 0; i < scenes.size(); ++i) {
    if (scenes[i].empty()) {
      return Status::InvalidData(
          "{}: row {} (token {}) has no scene name, so no split can keep its scene to one side (records: "
          "import-navidrive --dataroot names them)",
          path, i, tokens[i]);
    }
  }
  return Status::Ok();
}

// What a part's "navidrive.split" metadata says: the part, and how validation was chosen.
nlohmann::ordered_json SplitMetadata(const SceneSplitOptions& o, bool is_val) {
  nlohmann::ordered_json split = {{"part", is_val ? "val" : "train"}};
  if (!o.val_scenes_of.empty()) {
    split["val_scenes_of"] = o.val_scenes_of;
  } else if (o.folds > 0) {
    split["folds"] = o.folds, split["fold"] = o.fold, split["seed"] = o.seed;
  } else {
    split["val_scenes"] = o.num_val_scenes, split["seed"] = o.seed;
  }
  return split;
}

// One part (train or val) of the shard `r`: the runs of rows whose scene is in that part.
Status WritePart(const ShardReader& r, const std::vector<std::string>& scenes, const std::set<std::string>& val,
                 bool is_val, const SceneSplitOptions& o, const std::string& temp_path) {
  Schema schema = r.schema();
  schema.SetMetadata("navidrive.split", SplitMetadata(o, is_val).dump());
  NAVI_ASSIGN_OR_RETURN(auto w, ShardWriter::Open(temp_path, schema));
  int64_t base_row = 0;
  for (int b = 0; b < r.num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(RecordBatch batch, r.ReadBatch(b));
    // A scene's rows are contiguous: copy runs, not rows.
    for (int64_t i = 0; i < batch.num_rows;) {
      const bool in = (val.count(scenes[base_row + i]) > 0) == is_val;
      int64_t j = i + 1;
      while (j < batch.num_rows && ((val.count(scenes[base_row + j]) > 0) == is_val) == in) ++j;
      if (in) {
        for (int c = 0; c < w->builder().num_columns(); ++c) {
          NAVI_RETURN_IF_ERROR(AppendSlice(batch.column(c), i, j, &w->builder().column(c)));
        }
        NAVI_RETURN_IF_ERROR(w->EndRows(j - i));
      }
      i = j;
    }
    base_row += batch.num_rows;
  }
  NAVI_RETURN_IF_ERROR(w->Finish());
  log::Info("wrote {} rows for {}", w->rows_written(),
            (std::filesystem::path(o.out_dir) / std::filesystem::path(temp_path).filename()).string());
  return Status::Ok();
}

}  // namespace

Status SceneSplitOptions::Check() const {
  if (shards.empty()) return Status::InvalidArgument("at least the clips shard is required");
  if (out_dir.empty()) return Status::InvalidArgument("--out-dir is required");
  if (num_val_scenes < 1) return Status::InvalidArgument("--val-scenes must be >= 1");
  if (folds < 0 || (folds > 0 && (fold < 0 || fold >= folds))) {
    return Status::InvalidArgument("--fold must be in [0, --folds) (got --folds {} --fold {})", folds, fold);
  }
  if (folds == 1) return Status::InvalidArgument("--folds 1 holds out every scene: use 2 or more");
  if (folds > 0 && !val_scenes_of.empty()) return Status::InvalidArgument("--folds and --val-scenes-of exclude each other");
  return Status::Ok();
}

Status SplitByScene(const SceneSplitOptions& options) {
  NAVI_RETURN_IF_ERROR(options.Check());
  std::vector<std::string> tokens, scenes;
  NAVI_RETURN_IF_ERROR(ReadClipKeys(options.shards[0], &tokens, &scenes));
  NAVI_RETURN_IF_ERROR(CheckScenesNamed(tokens, scenes, options.shards[0]));
  NAVI_ASSIGN_OR_RETURN(const std::set<std::string> val, ValScenes(scenes, options));
  log::Info("{} of {} scenes to validation", val.size(), std::set<std::string>(scenes.begin(), scenes.end()).size());
  NAVI_ASSIGN_OR_RETURN(auto outputs, AtomicFileSet::Create(options.out_dir));
  for (const std::string& path : options.shards) {
    if (!std::filesystem::exists(path)) return Status::NotFound("shard {} does not exist", path);
    // Every column is copied: an invalid UTF-8 string in any of them must not reach the parts.
    NAVI_ASSIGN_OR_RETURN(auto r, ShardReader::Open(path, ReaderOptions{.check_utf8 = true}));
    NAVI_ASSIGN_OR_RETURN(auto t, ReadStringColumn(*r, "token"));
    NAVI_RETURN_IF_ERROR(CheckRowAligned(tokens, options.shards[0], t, path));
    const std::string base = std::filesystem::path(path).filename().string();
    for (const bool is_val : {false, true}) {
      const std::string name = (is_val ? "val_" : "train_") + base;
      NAVI_RETURN_IF_ERROR(WritePart(*r, scenes, val, is_val, options, outputs->TempPath(name)));
    }
  }
  return outputs->Commit();
}

}  // namespace navidrive::clip
