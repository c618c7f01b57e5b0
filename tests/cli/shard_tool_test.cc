// The `shard` tool as a user runs it: exit codes 0 / 1 / 2, errors that name the file, output
// on stdout and logs on stderr.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "shard/writer.h"
#include "test_data.h"

namespace navidrive {
namespace {

struct ToolRun {
  int exit_code;
  std::string out;  // stdout
  std::string err;  // stderr
};

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::string Dir() {
  const auto dir = std::filesystem::temp_directory_path() / ("navidrive_cli_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir.string();
}

ToolRun Shard(const std::string& args) {
  const char* bin = std::getenv("NAVIDRIVE_BIN");
  const std::string out = Dir() + "/stdout", err = Dir() + "/stderr";
  const std::string cmd = std::string(bin ? bin : "build/bin") + "/shard " + args + " >" + out + " 2>" + err;
  const int status = std::system(cmd.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, Slurp(out), Slurp(err)};
}

std::string Shard100(const std::string& name, uint64_t seed = 1) {
  const std::string path = Dir() + "/" + name;
  auto w = shard::ShardWriter::Open(path, shard::testing::MakeSchema(), shard::WriterOptions{40, shard::Compression::kNone, -1}).value();
  EXPECT_TRUE(shard::testing::WriteRows(w.get(), shard::testing::MakeRows(100, seed)).ok());
  EXPECT_TRUE(w->Finish().ok());
  return path;
}

TEST(ShardTool, HelpAndVersionExitZero) {
  const ToolRun help = Shard("--help");
  EXPECT_EQ(help.exit_code, 0);
  for (const char* sub : {"schema", "head", "cat", "stats", "validate", "diff"}) {
    EXPECT_NE(help.out.find(sub), std::string::npos) << sub;
  }
  const ToolRun version = Shard("--version");
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_NE(version.out.find("navidrive"), std::string::npos);
}

TEST(ShardTool, UsageErrorsExitTwo) {
  EXPECT_EQ(Shard("").exit_code, 2);
  EXPECT_EQ(Shard("frobnicate").exit_code, 2);
  EXPECT_EQ(Shard("head --rows=-3 " + Shard100("u.arrow")).exit_code, 2);
}

// A missing input is a runtime error (exit 1) that names the tool and the file, as in every tool.
TEST(ShardTool, MissingInputExitsOneNamingTheFile) {
  const ToolRun missing = Shard("stats " + Dir() + "/does-not-exist.arrow");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("[shard] error"), std::string::npos) << missing.err;
  EXPECT_NE(missing.err.find("does-not-exist.arrow"), std::string::npos) << missing.err;
}

TEST(ShardTool, CorruptFileExitsOneNamingTheFile) {
  const std::string good = Shard100("good.arrow");
  std::string bytes = Slurp(good);
  const std::string bad = Dir() + "/bad.arrow";
  std::ofstream(bad, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size() - 7));
  const ToolRun r = Shard("validate " + bad);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(bad), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("truncated"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty());
}

TEST(ShardTool, HeadCatStatsSchemaDiff) {
  const std::string a = Shard100("a.arrow");
  const ToolRun head = Shard("head -n 3 " + a);
  EXPECT_EQ(head.exit_code, 0);
  EXPECT_EQ(std::count(head.out.begin(), head.out.end(), '\n'), 3);
  EXPECT_EQ(head.out.rfind("{\"i8\":", 0), 0u) << head.out;
  EXPECT_NE(head.err.find("head"), std::string::npos) << "effective options are logged to stderr";

  const ToolRun csv = Shard("cat --format csv --limit 5 " + a);
  EXPECT_EQ(csv.exit_code, 0);
  EXPECT_EQ(csv.out.rfind("i8,i16,i32,i64,u8,", 0), 0u) << csv.out;

  const ToolRun stats = Shard("stats " + a);
  EXPECT_NE(stats.out.find("100 rows in 3 record batches"), std::string::npos) << stats.out;

  const ToolRun schema = Shard("schema " + a);
  EXPECT_NE(schema.out.find("pairs: list<fixed_size_list<float64, 2>>"), std::string::npos) << schema.out;
  const ToolRun declared = Shard("schema --declared clips");
  EXPECT_NE(declared.out.find("wp_future"), std::string::npos) << declared.out;

  EXPECT_EQ(Shard("diff " + a + " " + Shard100("a2.arrow")).exit_code, 0);
  const ToolRun differ = Shard("diff " + a + " " + Shard100("b.arrow", 2) + " --metadata");
  EXPECT_EQ(differ.exit_code, 1);
  EXPECT_NE(differ.out.find("column 'i8': "), std::string::npos) << differ.out;
  EXPECT_NE(differ.out.find("rows differ"), std::string::npos) << differ.out;

  // Merging parts written with --shard-style ranges gives the whole file back.
  const ToolRun merged = Shard("cat --out " + Dir() + "/m.arrow --batch-rows 40 " + a);
  EXPECT_EQ(merged.exit_code, 0) << merged.err;
  EXPECT_EQ(Slurp(Dir() + "/m.arrow"), Slurp(a));
}

}  // namespace
}  // namespace navidrive
