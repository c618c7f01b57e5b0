// Hand-made corruptions with the error each must produce (the fuzz test covers random ones).
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "shard/reader.h"
#include "shard/writer.h"
#include "test_data.h"

namespace navidrive::shard {
namespace {

std::string Dir() {
  const auto dir = std::filesystem::temp_directory_path() / ("navidrive_corrupt_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir.string();
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void WriteAll(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

std::string ValidFile(Compression c = Compression::kNone) {
  const std::string path = Dir() + "/valid_" + CompressionName(c) + ".arrow";
  auto w = ShardWriter::Open(path, testing::MakeSchema(), WriterOptions{50, c, -1}).value();
  EXPECT_TRUE(testing::WriteRows(w.get(), testing::MakeRows(120)).ok());
  EXPECT_TRUE(w->Finish().ok());
  return path;
}

// Opens and reads every batch; returns the first error.
Status ReadEverything(const std::string& path) {
  NAVI_ASSIGN_OR_RETURN(auto r, ShardReader::Open(path));
  for (int b = 0; b < r->num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(RecordBatch batch, r->ReadBatch(b));
  }
  return Status::Ok();
}

TEST(Corruption, TruncatedFileNamesFileAndReason) {
  const std::string bytes = ReadAll(ValidFile());
  const std::string path = Dir() + "/truncated.arrow";
  WriteAll(path, bytes.substr(0, bytes.size() / 2));
  const Status st = ReadEverything(path);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), StatusCode::kInvalidData);
  EXPECT_NE(st.message().find(path), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("truncated"), std::string::npos) << st.message();
}

TEST(Corruption, EmptyAndForeignFiles) {
  const std::string path = Dir() + "/empty.arrow";
  WriteAll(path, "");
  EXPECT_NE(ReadEverything(path).message().find("too short"), std::string::npos);
  WriteAll(path, "{\"token\": \"not arrow at all, just json\"}\n");
  EXPECT_NE(ReadEverything(path).message().find("not an Arrow IPC file"), std::string::npos);
  EXPECT_EQ(ReadEverything(Dir() + "/missing.arrow").code(), StatusCode::kNotFound);
}

TEST(Corruption, FooterLengthPastTheStart) {
  std::string bytes = ReadAll(ValidFile());
  const int32_t huge = 1 << 30;
  std::memcpy(&bytes[bytes.size() - 10], &huge, 4);
  const std::string path = Dir() + "/footer.arrow";
  WriteAll(path, bytes);
  const Status st = ReadEverything(path);
  EXPECT_NE(st.message().find("footer length"), std::string::npos) << st.message();
}

// Finds the body of the first record batch and corrupts the offsets of the utf8 column 'text'.
TEST(Corruption, DecreasingOffsetsAreCaught) {
  const std::string valid = ValidFile();
  auto r = ShardReader::Open(valid).value();
  RecordBatch batch = r->ReadBatch(0).value();
  const ArrayData& text = batch.column(r->schema().FieldIndex("text"));
  const int64_t pos = r->FileOffsetOf(text.values.data) + 4 * 10;  // offsets[10]
  ASSERT_GE(pos, 40);
  std::string bytes = ReadAll(valid);
  const int32_t bad = -5;
  std::memcpy(&bytes[pos], &bad, 4);
  const std::string path = Dir() + "/offsets.arrow";
  WriteAll(path, bytes);
  const Status st = ReadEverything(path);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("column 'text'"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("offsets decrease"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("record batch 0"), std::string::npos) << st.message();
}

TEST(Corruption, CorruptCompressedFrame) {
  const std::string valid = ValidFile(Compression::kZstd);
  std::string bytes = ReadAll(valid);
  // Flip bytes in the middle of the first batch body (after the 8-byte magic and the schema).
  for (size_t i = bytes.size() / 4; i < bytes.size() / 4 + 64; ++i) bytes[i] = static_cast<char>(bytes[i] ^ 0x5A);
  const std::string path = Dir() + "/zstd.arrow";
  WriteAll(path, bytes);
  const Status st = ReadEverything(path);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find(path), std::string::npos) << st.message();
}

}  // namespace
}  // namespace navidrive::shard
