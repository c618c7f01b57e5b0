// The clips shard, typed: ClipsReader hands out one batch at a time as views of every column
// (required ones always, optional ones as std::optional), ClipsWriter appends ClipsRow values in
// the one column order and typing that schemas/clips.json declares. Consumers never look a
// clips column up by name. Adding a column: declare it in schemas/clips.json, give it a view in
// ClipsBatch and a field in ClipsRow (both here), and fill it in the slicer.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "clip/clips_layout.h"
#include "shard/array.h"
#include "shard/metadata.h"
#include "shard/reader.h"
#include "shard/writer.h"
#include "util/status.h"

namespace navidrive::clip {

// The optional columns, in their declared (and written) order.
enum class ClipsColumn {
  kSceneToken,
  kLocation,
  kEgoPoseWorld,
  kLidarPath,
  kKeyframeTimeS,
  kImagePaths,
  kCamIntrinsic,
  kCamExtrinsic,
  kAgents,
  kKeyframeValid,  // nusc-slice --protocol keyframe only
};
inline constexpr int kNumOptionalColumns = 10;
inline constexpr int kNumRequiredColumns = 9;  // token ... ego_state_source
const char* ClipsColumnName(ClipsColumn column);

// A fixed_size_list<float64, width> column: row i is values[i * width, (i + 1) * width).
struct Float64Rows {
  const shard::ArrayData* array = nullptr;  // the list column (row validity)
  const double* values = nullptr;
  int width = 0;
  const double* row(int64_t i) const { return values + i * width; }
  double at(int64_t i, int k) const { return values[i * width + k]; }
  bool IsValid(int64_t i) const { return array->IsValid(i); }
};

// image_paths as nusc-slice writes it (fixed_size_list<utf8, 6>, null items for absent cameras)
// or as import-navidrive does (list<utf8>, the record's paths: 6, or none).
struct ImagePathsView {
  const shard::ArrayData* array = nullptr;
  const int32_t* offsets = nullptr;  // list<utf8> only
  int32_t list_size = 0;             // fixed_size_list only
  shard::StringView paths;
  // Entries of row i (0 for a null row).
  int64_t size(int64_t i) const;
  // Entry k of row i ("" for a null item), k < size(i).
  std::string_view entry(int64_t i, int64_t k) const;
  // Camera k's path (kCameraNames order); nullopt when the row does not hold one path per camera
  // or that camera is absent.
  std::optional<std::string_view> camera(int64_t i, int k) const;

 private:
  int64_t begin(int64_t i) const { return offsets ? offsets[i] : i * list_size; }
};

// agents: list<struct<frame, instance_token, category, x, y, z, width, length, height, yaw,
// visibility>>; row i's boxes are [list.begin(i), list.end(i)) of the field views.
struct AgentsView {
  shard::ListView list;
  shard::NumericView<int8_t> frame;
  shard::StringView instance_token;
  shard::StringView category;
  shard::NumericView<double> x, y, z, width, length, height, yaw;
  shard::NumericView<int8_t> visibility;
};

// keyframe_valid: per row, 1 for each wp_past then wp_future keyframe the clip holds (the
// keyframe_time_s order), 0 for one it has not (before the scene's start, after its end or past
// the protocol's horizon; such a waypoint holds the nearest held pose).
struct KeyframeValidRows {
  const uint8_t* values = nullptr;
  bool valid(int64_t i, int k) const { return values[i * kKeyframeTimeWidth + k] != 0; }
  // The future keyframes held before the first that is not (12 for a full window).
  int FutureHeld(int64_t i) const;
  int PastHeld(int64_t i) const;  // likewise, counted back from the current keyframe
};

// One record batch of a clips shard. Views borrow from `batch`, so a ClipsBatch moves but never
// copies.
struct ClipsBatch {
  ClipsBatch() = default;
  ClipsBatch(ClipsBatch&&) = default;
  ClipsBatch& operator=(ClipsBatch&&) = default;
  ClipsBatch(const ClipsBatch&) = delete;
  ClipsBatch& operator=(const ClipsBatch&) = delete;

  shard::RecordBatch batch;
  int64_t first_row = 0;  // shard row of the batch's row 0
  int64_t num_rows = 0;

  shard::StringView token;
  shard::StringView scene_name;
  shard::NumericView<int64_t> timestamp_us;
  Float64Rows wp_past;    // kPastWidth: kNumPast x (x, y, yaw), oldest first
  Float64Rows wp_future;  // kFutureWidth: kNumFuture x (x, y, yaw)
  shard::NumericView<double> speed_mps;
  Float64Rows accel_mps2;  // kAccelWidth
  shard::NumericView<double> yaw_rate_rps;
  shard::StringView ego_state_source;

  std::optional<shard::StringView> scene_token;
  std::optional<shard::StringView> location;
  std::optional<Float64Rows> ego_pose_world;   // kPoseWidth
  std::optional<shard::StringView> lidar_path;
  std::optional<Float64Rows> keyframe_time_s;  // kKeyframeTimeWidth: past, then future
  std::optional<ImagePathsView> image_paths;
  std::optional<Float64Rows> cam_intrinsic;    // kIntrinsicWidth
  std::optional<Float64Rows> cam_extrinsic;    // kExtrinsicWidth
  std::optional<AgentsView> agents;
  std::optional<KeyframeValidRows> keyframe_valid;
};

// Why row i of a waypoint column of `batch` (wp_past or wp_future) cannot be used: a NaN or an
// infinity, or a position farther than nusc::kMaxCoordinateM from the ego (a corrupt pose
// upstream). The error names row, token and value. ClipsWriter refuses such rows; shards from
// elsewhere may still hold them.
Status CheckWaypoints(const ClipsBatch& batch, const Float64Rows& column, int64_t i);

class ClipsReader {
 public:
  // Fails, naming the file, when it is not a declared clips shard (metadata, required columns)
  // or an optional column it carries has another type than the declared one.
  static Result<std::unique_ptr<ClipsReader>> Open(const std::string& path, shard::ReaderOptions options = {});

  const std::string& path() const { return shard_->path(); }
  const shard::ShardReader& shard() const { return *shard_; }
  int64_t num_rows() const { return shard_->num_rows(); }
  int num_batches() const { return shard_->num_batches(); }
  int64_t batch_rows(int b) const { return shard_->batch_rows(b); }
  bool has(ClipsColumn column) const { return optional_index_[static_cast<int>(column)] >= 0; }

  // Errors name the file, the column and the reason (a null item in a waypoint list, ...), and,
  // unless AcceptPartialClips was called, a row that does not hold all 17 keyframes (a sample of
  // nusc-slice --protocol keyframe: only eval-l2 scores those).
  Result<ClipsBatch> ReadBatch(int b) const;
  // For the evaluator, which scores such clips on the keyframes they hold.
  void AcceptPartialClips() { accept_partial_ = true; }
  // Every row's token, in order (the usual row-alignment key).
  Result<std::vector<std::string>> ReadTokens() const;

 private:
  ClipsReader() = default;
  Status ResolveColumns();
  Status ReadRequired(ClipsBatch* out) const;
  Status ReadOptional(ClipsBatch* out) const;
  Status RefusePartial(const ClipsBatch& b) const;

  std::unique_ptr<shard::ShardReader> shard_;
  int required_index_[kNumRequiredColumns] = {};
  int optional_index_[kNumOptionalColumns] = {};
  std::vector<int64_t> first_rows_;  // per batch
  bool accept_partial_ = false;
};

// One box of ClipsRow::agents.
struct ClipsAgent {
  int8_t frame = 0;  // 0: the current keyframe, 1..kNumFuture: the future ones
  std::string_view instance_token;
  std::string_view category;
  double x = 0, y = 0, z = 0, width = 0, length = 0, height = 0, yaw = 0;
  int8_t visibility = 0;
};

// One clip to append. Pointers and spans borrow the caller's memory for the Append call; the
// optional columns' fields are read only when the writer has that column.
struct ClipsRow {
  std::string_view token;
  std::string_view scene_name;
  int64_t timestamp_us = 0;
  const double* wp_past = nullptr;     // kPastWidth
  const double* wp_future = nullptr;   // kFutureWidth
  double speed_mps = 0;
  const double* accel_mps2 = nullptr;  // kAccelWidth
  double yaw_rate_rps = 0;
  std::string_view ego_state_source;

  std::string_view scene_token;
  std::optional<std::string_view> location;  // nullopt: null
  const double* ego_pose_world = nullptr;    // kPoseWidth
  std::string_view lidar_path;
  const double* keyframe_time_s = nullptr;   // kKeyframeTimeWidth
  // Per camera (nullopt: absent) with ImagePathsLayout::kPerCamera (kNumCameras entries); as the
  // record lists them with kAsListed.
  std::span<const std::optional<std::string_view>> image_paths;
  const double* cam_intrinsic = nullptr;     // kIntrinsicWidth
  const double* cam_extrinsic = nullptr;     // kExtrinsicWidth
  std::span<const ClipsAgent> agents;
  const uint8_t* keyframe_valid = nullptr;   // kKeyframeTimeWidth
};

enum class ImagePathsLayout {
  kPerCamera,  // fixed_size_list<utf8, 6>, the declared type (nusc-slice)
  kAsListed,   // list<utf8>, a released record's paths as they come (import-navidrive)
};

struct ClipsWriterOptions {
  std::vector<ClipsColumn> columns;  // optional columns to write (written in declared order)
  ImagePathsLayout image_paths_layout = ImagePathsLayout::kPerCamera;
  shard::WriterOptions writer;
};

class ClipsWriter {
 public:
  // The declared clips name and version with this producer; add params and inputs, then Open.
  static Result<shard::ShardMetadata> Metadata(const std::string& producer);
  static Result<std::unique_ptr<ClipsWriter>> Open(const std::string& path, const ClipsWriterOptions& options,
                                                   shard::ShardMetadata metadata);
  // The schema Open writes (the declared required columns, then the chosen optional ones).
  static Result<shard::Schema> MakeSchema(const ClipsWriterOptions& options, const shard::ShardMetadata& metadata);

  Status Append(const ClipsRow& row);
  // Sizes the agents buffers for this many boxes and string bytes at once (they hold most of a
  // large shard; grown by doubling they would be copied and zeroed twice over).
  Status ReserveAgents(int64_t boxes, int64_t instance_bytes, int64_t category_bytes);
  Status Finish() { return writer_->Finish(); }
  int64_t rows_written() const { return writer_->rows_written(); }

 private:
  explicit ClipsWriter(std::unique_ptr<shard::ShardWriter> writer);
  Status AppendRequired(const ClipsRow& row);
  Status AppendOptional(const ClipsRow& row);
  Status AppendImagePaths(std::span<const std::optional<std::string_view>> paths);
  Status AppendAgents(std::span<const ClipsAgent> agents);

  // The builders' types follow from the schema MakeSchema wrote.
  template <typename B>
  static B& Column(shard::ArrayBuilder* builder) {
    return static_cast<B&>(*builder);
  }

  std::unique_ptr<shard::ShardWriter> writer_;
  shard::ArrayBuilder* required_[kNumRequiredColumns] = {};
  shard::ArrayBuilder* optional_[kNumOptionalColumns] = {};  // by ClipsColumn; nullptr when not written
};

}  // namespace navidrive::clip
