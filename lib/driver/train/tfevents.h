// TensorBoard event files for driver-sft train: the rows of metrics.csv as scalar summaries
// (train/loss, train/lr, train/tokens_per_s, val/loss), so `tensorboard --logdir MODEL_DIR` plots
// the run. Written from the format's definition: a file is a sequence of TFRecords (uint64 length,
// uint32 masked CRC-32C of the length, the data, uint32 masked CRC-32C of the data; little
// endian), each data a serialized tensorflow.Event protobuf — wall_time (field 1, double), step
// (2, int64), file_version (3, string; the first record, "brain.Event:2") or summary (5: Summary
// { repeated Value value = 1 }, Value { string tag = 1; float simple_value = 2 }).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "util/status.h"

namespace navidrive::driver {

// CRC-32C (Castagnoli), and the TFRecord mask: ((crc >> 15) | (crc << 17)) + 0xa282ead8.
uint32_t Crc32c(std::string_view data);
uint32_t MaskedCrc32c(std::string_view data);

// One TFRecord around `data`.
std::string TfRecord(std::string_view data);

// The serialized Event protobufs.
std::string FileVersionEvent(double wall_time);
std::string ScalarEvent(double wall_time, int64_t step, std::string_view tag, float value);

struct CsvScalar {
  int row = 0;  // data row of the CSV (0: the first after the header)
  std::string tag;
  int64_t step = 0;
  float value = 0;
};
// The scalars of metrics.csv text (header "epoch,step,kind,lr,loss,target_tokens,tokens_per_s"):
// a train row gives train/loss, train/lr and, when its tokens_per_s is there, train/tokens_per_s;
// a val row gives val/loss. Empty fields give nothing; a row that does not parse is an error that
// names its line.
Result<std::vector<CsvScalar>> ScalarsOfMetricsCsv(std::string_view csv);

// Writes the whole event file for `csv` to DIR/events.out.tfevents.<start_time>.driver-sft
// (atomically: a growing run rewrites it with the same records first), and removes other
// *tfevents* files in DIR — a run's file holds every row of its metrics.csv, those kept from a
// resumed run included, so older files would only repeat them. row_wall_times[i]: when the CSV's
// data row i was written; rows past its end get `start_time`.
Status WriteEventFile(const std::string& dir, double start_time, std::string_view csv,
                      const std::vector<double>& row_wall_times);

}  // namespace navidrive::driver
