// TensorBoard event files (tfevents.h): CRC, wire bytes by hand, CSV rows.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "driver/train/tfevents.h"
#include "event_file_reader.h"

namespace navidrive::driver {
namespace {

using testing::TestMaskedCrc32c;

TEST(TfEvents, Crc32cCheckValueMaskAndWireFormat) {
  EXPECT_EQ(Crc32c("123456789"), 0xE3069283u);  // the CRC-32C catalogue's check value
  EXPECT_EQ(Crc32c(""), 0u);
  EXPECT_EQ(MaskedCrc32c("123456789"), 0xc78ab0e5u);  // ((c >> 15) | (c << 17)) + 0xa282ead8, by hand
  EXPECT_EQ(TestMaskedCrc32c("123456789"), 0xc78ab0e5u);  // the test's own CRC agrees
  // Event{wall_time: 0 (field 1, fixed64), step: 3 (2, varint), summary (5): Summary{value (1):
  // Value{tag (1): "a", simple_value (2, fixed32): 1.5f = 0x3fc00000}}}
  const std::string value = std::string("\x0a\x01" "a" "\x15\x00\x00\xc0\x3f", 8);
  const std::string summary = std::string("\x0a\x08", 2) + value;
  const std::string event = std::string("\x09\0\0\0\0\0\0\0\0\x10\x03\x2a\x0a", 13) + summary;
  EXPECT_EQ(ScalarEvent(0.0, 3, "a", 1.5f), event);
  EXPECT_EQ(FileVersionEvent(0.0), std::string("\x09\0\0\0\0\0\0\0\0\x1a\x0d" "brain.Event:2", 24));
  // TFRecord: length 13 as uint64, its masked CRC, the data, the data's masked CRC.
  const std::string rec = TfRecord(event);
  ASSERT_EQ(rec.size(), 8 + 4 + event.size() + 4);
  EXPECT_EQ(rec.substr(0, 8), std::string("\x17\0\0\0\0\0\0\0", 8));  // 23 bytes
  EXPECT_EQ(rec.substr(12, event.size()), event);
}

TEST(TfEvents, MetricsCsvRowsAndBadRows) {
  auto s = ScalarsOfMetricsCsv("epoch,step,kind,lr,loss,target_tokens,tokens_per_s\n1,0,train,0.001,2.5,10,500.0\n"
                               "1,1,train,0.002,2.25,10,\n1,2,val,,2.125,,\n");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ(s->size(), 6u);
  const std::vector<std::string> tags = {"train/loss", "train/lr", "train/tokens_per_s", "train/loss", "train/lr",
                                         "val/loss"};
  const std::vector<float> values = {2.5f, 0.001f, 500.0f, 2.25f, 0.002f, 2.125f};
  const std::vector<int64_t> steps = {0, 0, 0, 1, 1, 2};
  const std::vector<int> rows = {0, 0, 0, 1, 1, 2};
  for (size_t i = 0; i < 6; ++i) {
    EXPECT_EQ((*s)[i].tag, tags[i]);
    EXPECT_EQ((*s)[i].value, values[i]);
    EXPECT_EQ((*s)[i].step, steps[i]);
    EXPECT_EQ((*s)[i].row, rows[i]);
  }
  auto bad = ScalarsOfMetricsCsv("epoch,step,kind,lr,loss,target_tokens,tokens_per_s\n1,0,train,0.1,nan-ish,1,\n");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().ToString().find("line 2: train/loss is not a number"), std::string::npos)
      << bad.status().ToString();
  EXPECT_FALSE(ScalarsOfMetricsCsv("1,0,test,0.1,1,1,\n").ok());
  EXPECT_FALSE(ScalarsOfMetricsCsv("1,0,train,0.1,1\n").ok());
}

}  // namespace
}  // namespace navidrive::driver
