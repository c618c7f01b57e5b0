// Internal to lib/driver: a training run's metrics.csv (header kMetricsHeader: one row per
// optimizer step, one per epoch's validation) and beside it the same rows as a TensorBoard event
// file (tfevents.h), rewritten whole whenever the run saves them.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "util/status.h"

namespace navidrive::driver {

inline constexpr char kMetricsHeader[] = "epoch,step,kind,lr,loss,target_tokens,tokens_per_s\n";

// Seconds since the Unix epoch (the event file's wall times).
double UnixNow();

class MetricsLog {
 public:
  MetricsLog();
  // Keeps the data rows of an earlier run's metrics.csv up to epoch `keep_through` (--resume);
  // they are stamped with this run's start time.
  void KeepEarlierRows(const std::string& csv_path, int keep_through);
  // tokens_per_s absent: the field stays empty.
  void AddTrain(int epoch, int64_t step, double lr, double loss, int64_t target_tokens,
                std::optional<double> tokens_per_s);
  void AddVal(int epoch, int64_t step, double loss);
  // DIR/metrics.csv and the event file.
  Status Write(const std::string& out_dir) const;

  const std::string& csv() const { return csv_; }

 private:
  std::string csv_;
  double start_time_;
  std::vector<double> row_times_;  // when each data row was added
};

}  // namespace navidrive::driver
