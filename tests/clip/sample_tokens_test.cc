// nusc-slice --sample-tokens: exactly the listed windows, the same rows as a full slice writes,
// listed tokens that are no window counted, and a malformed list refused naming file and line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>

#include "clip/clips_shard.h"
#include "clip/sample_tokens.h"
#include "clip/slicer.h"
#include "synth/synth.h"

namespace navidrive::clip {
namespace {

namespace fs = std::filesystem;

std::string TempDir() {
  const auto dir = fs::temp_directory_path() / ("navidrive_sample_tokens_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir.string();
}

std::string WriteFile(const std::string& name, const std::string& text) {
  const std::string path = TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

// token -> wp_future of every row of a clips shard.
std::map<std::string, std::vector<double>> FutureByToken(const std::string& path) {
  std::map<std::string, std::vector<double>> out;
  auto reader = ClipsReader::Open(path).value();
  for (int b = 0; b < reader->num_batches(); ++b) {
    ClipsBatch batch = reader->ReadBatch(b).value();
    for (int64_t i = 0; i < batch.num_rows; ++i) {
      const double* row = batch.wp_future.row(i);
      out[std::string(batch.token[i])] = std::vector<double>(row, row + batch.wp_future.width);
    }
  }
  return out;
}

TEST(SampleTokens, SlicesExactlyTheListedWindows) {
  synth::SynthOptions so;
  so.out_dir = TempDir() + "/synth";
  so.num_scenes = 2;
  so.images = 0;
  so.overwrite = true;
  ASSERT_TRUE(synth::RunSynth(so).ok());
  SliceOptions o;
  o.dataroot = so.out_dir;
  o.version = "v1.0-mini";
  o.out_path = TempDir() + "/all.arrow";
  ASSERT_TRUE(RunSlice(o).ok());
  const auto all = FutureByToken(o.out_path);
  ASSERT_EQ(all.size(), 2u * 24u);
  std::vector<std::string> picked;
  for (const auto& [token, future] : all) {
    if (picked.size() < 5) picked.push_back(token);
  }
  o.sample_tokens_path = WriteFile("list.txt", "# five windows and a token of no window\n" + picked[0] + "\n\n  " +
                                                   picked[1] + "  \n" + picked[2] + "\n" + picked[3] + "\n" +
                                                   picked[4] + "\nffffffffffffffffffffffffffffffff\n");
  o.out_path = TempDir() + "/some.arrow";
  SliceStats stats;
  const Status st = RunSlice(o, &stats);
  ASSERT_TRUE(st.ok()) << st.ToString();
  const auto some = FutureByToken(o.out_path);
  ASSERT_EQ(some.size(), 5u);
  for (const std::string& t : picked) {
    ASSERT_TRUE(some.count(t)) << t;
    EXPECT_EQ(some.at(t), all.at(t)) << t;
  }
  EXPECT_EQ(stats.windows, 5);
  EXPECT_EQ(stats.windows_not_listed, 2 * 24 - 5);
  EXPECT_EQ(stats.tokens_listed, 6);
  EXPECT_EQ(stats.tokens_not_windows, 1);
}

TEST(SampleTokens, MalformedListsAreRefusedNamingTheLine) {
  const std::string two = WriteFile("two.txt", "aaaa\nbbbb cccc\n");
  Status st = ReadSampleTokens(two).status();
  EXPECT_EQ(st.code(), StatusCode::kInvalidData);
  EXPECT_NE(st.message().find(two + ":2: expected one sample token per line, found 'cccc'"), std::string::npos)
      << st.message();
  const std::string twice = WriteFile("twice.txt", "aaaa\n# c\naaaa\n");
  st = ReadSampleTokens(twice).status();
  EXPECT_NE(st.message().find(twice + ":3: sample token aaaa listed twice"), std::string::npos) << st.message();
  const std::string none = WriteFile("none.txt", "# nothing\n\n");
  EXPECT_NE(ReadSampleTokens(none).status().message().find("lists no sample token"), std::string::npos);
  EXPECT_EQ(ReadSampleTokens(TempDir() + "/absent.txt").status().code(), StatusCode::kIOError);
}

}  // namespace
}  // namespace navidrive::clip
