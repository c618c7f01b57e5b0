#include "driver/train/metrics_log.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>

#include "driver/train/tfevents.h"
#include "util/file.h"

namespace navidrive::driver {

double UnixNow() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }

MetricsLog::MetricsLog() : csv_(kMetricsHeader), start_time_(UnixNow()) {}

void MetricsLog::KeepEarlierRows(const std::string& csv_path, int keep_through) {
  std::ifstream in(csv_path);
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (header) {
      header = false;
      continue;
    }
    if (std::atoi(line.c_str()) > keep_through) continue;
    csv_ += line + "\n";
    row_times_.push_back(start_time_);
  }
}

void MetricsLog::AddTrain(int epoch, int64_t step, double lr, double loss, int64_t target_tokens,
                          std::optional<double> tokens_per_s) {
  csv_ += fmt::format("{},{},train,{:.6g},{:.6f},{},", epoch, step, lr, loss, target_tokens);
  if (tokens_per_s) csv_ += fmt::format("{:.1f}", *tokens_per_s);
  csv_ += "\n";
  row_times_.push_back(UnixNow());
}

void MetricsLog::AddVal(int epoch, int64_t step, double loss) {
  csv_ += fmt::format("{},{},val,,{:.6f},,\n", epoch, step, loss);
  row_times_.push_back(UnixNow());
}

Status MetricsLog::Write(const std::string& out_dir) const {
  NAVI_RETURN_IF_ERROR(WriteFileAtomic((std::filesystem::path(out_dir) / "metrics.csv").string(), csv_));
  return WriteEventFile(out_dir, start_time_, csv_, row_times_);
}

}  // namespace navidrive::driver
