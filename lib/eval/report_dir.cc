#include "eval/internal/report_dir.h"

#include <array>
#include <filesystem>
#include <string_view>

namespace navidrive::eval {

namespace fs = std::filesystem;

namespace {

bool EndsWith(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

// A file name eval-l2 writes into a report directory (or an atomic writer's temp of one).
bool IsReportFileName(std::string_view name) {
  static constexpr std::array<std::string_view, 5> kFixed = {"metrics.json", "report.json", "report.md",
                                                             "per_clip.arrow", "index.html"};
  for (std::string_view f : kFixed) {
    if (name == f) return true;
  }
  if (EndsWith(name, ".png") || EndsWith(name, ".glb")) return true;
  return name.size() > 1 && name[0] == '.' && name.find(".tmp-") != std::string_view::npos;
}

}  // namespace

Status CheckReplaceableReportDir(const std::string& out_dir) {
  std::error_code ec;
  const fs::file_status st = fs::status(out_dir, ec);
  if (!fs::exists(st)) return Status::Ok();
  if (!fs::is_directory(st)) return Status::InvalidArgument("--out {}: exists and is not a directory", out_dir);
  for (fs::directory_iterator it(out_dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (it->is_regular_file(ec) && IsReportFileName(name)) continue;
    return Status::InvalidArgument(
        "--out {}: holds {}, which eval-l2 did not write; the report directory is replaced whole, so give a new "
        "directory or an earlier report's",
        out_dir, name);
  }
  if (ec) return Status::IOError("--out {}: cannot list: {}", out_dir, ec.message());
  return Status::Ok();
}

Result<std::unique_ptr<AtomicDirectory>> CreateReportDir(const std::string& out_dir) {
  // a path past PATH_MAX, said so
  if (const auto checked = ResolveOutputDirectory(out_dir); !checked.ok()) return checked.status();
  std::string trimmed = out_dir;
  while (trimmed.size() > 1 && trimmed.back() == '/') trimmed.pop_back();
  const fs::path parent = fs::path(trimmed).parent_path();
  std::error_code ec;
  if (!parent.empty()) fs::create_directories(parent, ec);
  if (ec) return Status::IOError("cannot create {}, the parent of the report directory: {}", parent.string(), ec.message());
  return AtomicDirectory::Create(out_dir);
}

}  // namespace navidrive::eval
