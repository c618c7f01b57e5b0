// Runs a built tool (NAVIDRIVE_BIN/<tool>) as a user would, and the scratch data the attacks mutate.
#pragma once

#include <string>

namespace navidrive::robustness {

struct ToolRun {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// A fresh directory for one test.
std::string TestDir(const std::string& name);
ToolRun RunTool(const std::string& tool, const std::string& args);

// A one-scene synthetic dataroot (v1.0-mini, no images, no sweeps) at `dir`.
void MakeDataroot(const std::string& dir);

}  // namespace navidrive::robustness
