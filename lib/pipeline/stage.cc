#include "pipeline/stage.h"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstring>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "pipeline/stage_lock.h"
#include "util/file.h"
#include "util/hash.h"
#include "util/logging.h"
#include "util/version.h"

namespace navidrive::pipeline {
namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

Status StageSpec::Check() const {
  if (manifest_path.empty()) return Status::InvalidArgument("--manifest is required");
  if (command.empty()) return Status::InvalidArgument("no command given (put it after --)");
  if (outputs.empty()) return Status::InvalidArgument("at least one --out is required");
  // The manifest is deleted before the command runs and written after it: as an input it would be
  // gone, as an output replaced by the manifest JSON.
  std::vector<FlagPath> others;
  for (const std::string& in : inputs) others.push_back({"--in", in});
  for (const std::string& in : optional_inputs) others.push_back({"--optional-in", in});
  for (const std::string& out : outputs) others.push_back({"--out", out});
  std::vector<FlagPath> ins, outs;
  for (const std::string& in : inputs) ins.push_back({"--in", in});
  for (const std::string& out : outputs) outs.push_back({"--out", out});
  NAVI_RETURN_IF_ERROR(CheckOutputsDistinct(outs, ins));
  for (const FlagPath& other : others) {
    if (SameFile(manifest_path, other.path)) {
      return Status::InvalidArgument("--manifest {} is the same file as {} {}", manifest_path, other.flag, other.path);
    }
  }
  // Checked before the command runs, not when its manifest cannot be written after it.
  const fs::path dir = fs::path(manifest_path).has_parent_path() ? fs::path(manifest_path).parent_path() : ".";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    return Status::InvalidArgument("--manifest {}: {} {}", manifest_path, dir.string(),
                                   fs::exists(dir, ec) ? "is not a directory" : "does not exist");
  }
  return Status::Ok();
}

Result<std::string> HashPath(const std::string& path) {
  std::error_code ec;
  if (fs::is_regular_file(path, ec)) return HashFile(path);
  if (!fs::is_directory(path, ec)) return Status::NotFound("{}: no such file or directory", path);
  std::vector<std::string> files;
  for (auto it = fs::recursive_directory_iterator(path, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    if (it->is_regular_file(ec)) files.push_back(fs::relative(it->path(), path, ec).string());
  }
  if (ec) return Status::IOError("{}: cannot list: {}", path, ec.message());
  std::sort(files.begin(), files.end());
  Hasher h;
  for (const std::string& f : files) {
    NAVI_ASSIGN_OR_RETURN(const std::string fh, HashFile((fs::path(path) / f).string()));
    h.Update(f);
    h.Update(std::string_view("\0", 1));
    h.Update(fh);
  }
  return h.HexDigest();
}

namespace {

// The executable command[0] names: a path, or looked up on PATH.
std::string Resolve(const std::string& program) {
  if (program.find('/') != std::string::npos) return program;
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "/usr/bin:/bin";
  size_t start = 0;
  while (start <= dirs.size()) {
    const size_t end = std::min(dirs.find(':', start), dirs.size());
    const fs::path candidate = fs::path(dirs.substr(start, end - start)) / program;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate.string();
    start = end + 1;
  }
  return program;
}

Result<json> Key(const StageSpec& spec) {
  json key;
  key["navidrive_version"] = std::string(kVersion);
  key["command"] = spec.command;
  auto tool_hash = HashFile(Resolve(spec.command[0]));
  key["tool_hash"] = tool_hash.ok() ? *tool_hash : "";
  key["inputs"] = json::object();
  for (const std::string& in : spec.inputs) {
    auto h = HashPath(in);
    if (!h.ok()) return h.status().WithContext("stage " + spec.name + ": input");
    key["inputs"][in] = *h;
  }
  for (const std::string& in : spec.optional_inputs) {
    auto h = HashPath(in);
    if (!h.ok() && h.status().code() != StatusCode::kNotFound) {
      return h.status().WithContext("stage " + spec.name + ": input");
    }
    key["inputs"][in] = h.ok() ? *h : "absent";
  }
  return key;
}

}  // namespace

Result<bool> IsUpToDate(const StageSpec& spec, std::string* reason) {
  auto text = ReadFileToString(spec.manifest_path);
  if (!text.ok()) {
    *reason = "no manifest";
    return false;
  }
  const json manifest = json::parse(*text, nullptr, false);
  if (manifest.is_discarded() || !manifest.is_object()) {
    *reason = "unreadable manifest";
    return false;
  }
  NAVI_ASSIGN_OR_RETURN(const json key, Key(spec));
  for (const char* field : {"navidrive_version", "command", "tool_hash"}) {
    if (manifest.value(field, json()) != key[field]) {
      *reason = std::string(field == std::string("command") ? "command changed"
                            : field == std::string("tool_hash") ? "tool binary changed"
                                                                : "navidrive version changed");
      return false;
    }
  }
  const json old_inputs = manifest.value("inputs", json::object());
  for (const auto& [path, hash] : key["inputs"].items()) {
    if (old_inputs.value(path, json()) != hash) {
      *reason = "input " + path + " changed";
      return false;
    }
  }
  if (old_inputs.size() != key["inputs"].size()) {
    *reason = "inputs changed";
    return false;
  }
  const json old_outputs = manifest.value("outputs", json::object());
  for (const std::string& out : spec.outputs) {
    auto h = HashPath(out);
    if (!h.ok()) {
      *reason = "output " + out + " missing";
      return false;
    }
    if (old_outputs.value(out, json()) != *h) {
      *reason = "output " + out + " modified since the last run";
      return false;
    }
  }
  *reason = "up to date";
  return true;
}

namespace {

// Brings make's view in line with an up-to-date stage: the outputs are current, so they get a
// current mtime and the next make run finds nothing to do (their content is untouched).
void TouchOutputs(const StageSpec& spec) {
  for (const std::string& out : spec.outputs) {
    std::error_code ignored;
    fs::last_write_time(out, fs::file_time_type::clock::now(), ignored);
  }
  std::error_code ignored;
  fs::last_write_time(spec.manifest_path, fs::file_time_type::clock::now(), ignored);
}

// Runs spec.command (no shell) and waits for it; its wait status.
Result<int> RunCommand(const StageSpec& spec) {
  std::vector<char*> argv;
  for (const std::string& a : spec.command) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) return Status::IOError("stage {}: fork failed: {}", spec.name, std::strerror(errno));
  if (pid == 0) {
    ::execvp(argv[0], argv.data());
    std::fprintf(stderr, "stage %s: cannot run %s: %s\n", spec.name.c_str(), argv[0], std::strerror(errno));
    ::_exit(127);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return Status::IOError("stage {}: waitpid failed: {}", spec.name, std::strerror(errno));
  }
  return status;
}

std::string SignalName(int signal) {
  const char* name = ::strsignal(signal);
  return fmt::format("signal {} ({})", signal, name != nullptr ? name : "unknown");
}

// What a failed command's wait status means, for the stage's error: the shell conventions for
// 126, 127 and 128 + N are spelled out, since make only shows the bare number.
std::string DescribeFailure(int wait_status) {
  if (WIFSIGNALED(wait_status)) return "was killed by " + SignalName(WTERMSIG(wait_status));
  const int code = WEXITSTATUS(wait_status);
  if (code == 127) return "exited with code 127: the command was not found or could not be run";
  if (code == 126) return "exited with code 126: the command is not executable";
  if (code > 128 && code < 128 + 65) {
    return fmt::format("exited with code {}: a process it ran was killed by {}", code, SignalName(code - 128));
  }
  return fmt::format("exited with code {}", code);
}

// The run's key plus the stage name and the outputs' hashes.
Status WriteManifest(const StageSpec& spec, json manifest) {
  manifest["stage"] = spec.name;
  manifest["outputs"] = json::object();
  for (const std::string& out : spec.outputs) {
    auto h = HashPath(out);
    if (!h.ok()) return Status::Internal("stage {}: the command succeeded but did not write {}", spec.name, out);
    manifest["outputs"][out] = *h;
  }
  return WriteFileAtomic(spec.manifest_path, manifest.dump(2) + "\n");
}

// Before a rerun: the directory outputs the previous run of this stage wrote and nobody changed
// since (their hash is the old manifest's) are stale, and a tool must not find the old run's files
// in them (driver-sft train refuses a directory holding a run). Files are replaced atomically by
// their writers and are left to them; an output edited since, or not in the manifest, is kept.
void RemoveStaleDirectoryOutputs(const StageSpec& spec) {
  auto text = ReadFileToString(spec.manifest_path);
  if (!text.ok()) return;
  const json manifest = json::parse(*text, nullptr, false);
  if (manifest.is_discarded() || !manifest.is_object() || !manifest.contains("outputs")) return;
  const json& old_outputs = manifest["outputs"];
  if (!old_outputs.is_object()) return;
  for (const std::string& out : spec.outputs) {
    std::error_code ec;
    if (fs::is_symlink(out, ec) || !fs::is_directory(out, ec) || !old_outputs.contains(out)) continue;
    auto h = HashPath(out);
    if (!h.ok() || old_outputs[out] != *h) continue;
    fs::remove_all(out, ec);
    if (ec) {
      log::Warn("{}: cannot remove the previous run's {}: {}", spec.name, out, ec.message());
    } else {
      log::Info("{}: removed the previous run's {} (stale: the stage runs again)", spec.name, out);
    }
  }
}

}  // namespace

Status RunStage(const StageSpec& spec, StageResult* result) {
  NAVI_RETURN_IF_ERROR(spec.Check());
  *result = StageResult{};
  NAVI_ASSIGN_OR_RETURN(const auto lock, StageLock::Acquire(spec.manifest_path, spec.name, spec.wait));
  if (spec.force) {
    result->reason = "forced";
  } else {
    NAVI_ASSIGN_OR_RETURN(const bool fresh, IsUpToDate(spec, &result->reason));
    if (fresh) {
      TouchOutputs(spec);
      log::Info("{}: up to date ({})", spec.name, spec.manifest_path);
      return Status::Ok();
    }
  }
  NAVI_ASSIGN_OR_RETURN(json key, Key(spec));
  log::Info("{}: running ({})", spec.name, result->reason);
  RemoveStaleDirectoryOutputs(spec);
  // A stale manifest must not survive a failed run.
  std::error_code ec;
  fs::remove(spec.manifest_path, ec);
  const auto start = std::chrono::steady_clock::now();
  NAVI_ASSIGN_OR_RETURN(const int wait_status, RunCommand(spec));
  result->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result->exit_code = WIFEXITED(wait_status) ? WEXITSTATUS(wait_status) : 128 + WTERMSIG(wait_status);
  result->ran = true;
  if (result->exit_code != 0) {
    return Status(StatusCode::kAborted,
                  fmt::format("stage {}: `{}` {}", spec.name, spec.command[0], DescribeFailure(wait_status)));
  }
  NAVI_RETURN_IF_ERROR(WriteManifest(spec, std::move(key)));
  // The main job's summary reads this line for the stage's wall time (scripts/main-job.sh).
  log::Info("{}: done in {:.1f} s", spec.name, result->seconds);
  return Status::Ok();
}

}  // namespace navidrive::pipeline
