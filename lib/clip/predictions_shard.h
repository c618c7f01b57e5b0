// The predictions shard, typed: per row a list of K candidate trajectories. Other writers' shards
// are read as well as ours: candidates as fixed_size_list or list, values float32 or float64.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "shard/array.h"
#include "shard/reader.h"
#include "util/status.h"

namespace navidrive::clip {

// A float32 / float64 array, value i as double (NaN for a null).
struct FloatValues {
  const shard::ArrayData* array = nullptr;
  const float* f32 = nullptr;
  const double* f64 = nullptr;
  double operator[](int64_t i) const;
};

// The waypoints column of one batch: row i's candidates are [outer.begin(i), outer.end(i)), and
// candidate c's values are [begin(c), begin(c) + size(c)) of `values`.
struct CandidateLists {
  shard::ListView outer;
  const shard::ArrayData* candidates = nullptr;
  int32_t fixed_size = 0;                  // fixed_size_list candidates
  const int32_t* inner_offsets = nullptr;  // list candidates
  FloatValues values;

  int64_t begin(int64_t c) const { return inner_offsets ? inner_offsets[c] : c * fixed_size; }
  int64_t size(int64_t c) const { return inner_offsets ? inner_offsets[c + 1] - inner_offsets[c] : fixed_size; }
};

struct PredictionsBatch {
  shard::RecordBatch batch;
  int64_t num_rows = 0;
  shard::StringView token;
  CandidateLists waypoints;
};

class PredictionsReader {
 public:
  // Fails, naming the file, without a utf8 token column and a list-of-candidates waypoints one; a
  // schema name of another kind is logged, not refused.
  static Result<std::unique_ptr<PredictionsReader>> Open(const std::string& path);

  const std::string& path() const { return shard_->path(); }
  int num_batches() const { return shard_->num_batches(); }
  int64_t num_rows() const { return shard_->num_rows(); }
  Result<PredictionsBatch> ReadBatch(int b) const;
  // Every row's token (nullopt for a null).
  Result<std::vector<std::optional<std::string>>> ReadTokens() const;

 private:
  PredictionsReader() = default;
  std::unique_ptr<shard::ShardReader> shard_;
  int token_ = -1;
  int waypoints_ = -1;
};

}  // namespace navidrive::clip
