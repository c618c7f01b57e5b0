#include "tool_run.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "synth/synth.h"

namespace navidrive::robustness {
namespace {

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

}  // namespace

std::string TestDir(const std::string& name) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("navidrive_robustness_" + std::to_string(::getpid())) / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

ToolRun RunTool(const std::string& tool, const std::string& args) {
  const char* bin = std::getenv("NAVIDRIVE_BIN");
  const std::string base = TestDir("run_" + tool);
  const std::string out = base + "/stdout", err = base + "/stderr";
  const std::string cmd = std::string(bin ? bin : "build/bin") + "/" + tool + " " + args + " >" + out + " 2>" + err;
  const int status = std::system(cmd.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, Slurp(out), Slurp(err)};
}

void MakeDataroot(const std::string& dir) {
  synth::SynthOptions o;
  o.out_dir = dir;
  o.num_scenes = 1;
  o.seed = 3;
  o.images = 0;
  o.sweeps = false;
  o.overwrite = true;
  const Status st = synth::RunSynth(o, nullptr);
  ASSERT_TRUE(st.ok()) << st.ToString();
}

}  // namespace navidrive::robustness
