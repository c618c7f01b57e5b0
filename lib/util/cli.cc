#include "util/cli.h"

#include <charconv>

#include "util/interrupt.h"
#include "util/logging.h"
#include "util/redact.h"
#include "util/version.h"

namespace navidrive::cli {

int ExitCodeFor(const Status& status) {
  if (status.ok()) return kExitOk;
  if (status.code() == StatusCode::kInvalidArgument) return kExitUsageError;
  return kExitRuntimeError;
}

Result<ShardSpec> ShardSpec::Parse(std::string_view text) {
  const size_t slash = text.find('/');
  ShardSpec s;
  auto parse_int = [](std::string_view t, int* out) {
    auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), *out);
    return ec == std::errc() && p == t.data() + t.size();
  };
  if (slash == std::string_view::npos || !parse_int(text.substr(0, slash), &s.index) ||
      !parse_int(text.substr(slash + 1), &s.count)) {
    return Status::InvalidArgument("--shard '{}': expected I/N, e.g. 0/4", text);
  }
  if (s.count < 1 || s.index < 0 || s.index >= s.count) {
    return Status::InvalidArgument("--shard '{}': need 0 <= I < N", text);
  }
  return s;
}

std::pair<int64_t, int64_t> ShardSpec::Range(int64_t total) const {
  // total * index can pass 2^63 only for absurd totals; split the product to stay exact.
  auto bound = [&](int64_t i) { return total / count * i + total % count * i / count; };
  return {bound(index), bound(index + 1)};
}

std::string ShardSpec::ToString() const { return fmt::format("{}/{}", index, count); }

Tool::Tool(std::string name, std::string description, const std::string& tool_version_flag)
    : name_(std::move(name)), app_(std::move(description), name_) {
  app_.set_version_flag(tool_version_flag, std::string(name_) + " (navidrive) " + kVersion);
  app_.add_flag("-v,--verbose", verbose_, "Log debug messages");
  app_.add_flag("-q,--quiet", quiet_, "Log only warnings and errors");
  app_.get_formatter()->column_width(34);
  app_.require_subcommand(0, 1);
  app_.fallthrough();
  log::SetTool(name_);
}

CLI::App* Tool::AddSubcommand(const std::string& name, const std::string& description, std::function<Status()> body) {
  CLI::App* sub = app_.add_subcommand(name, description);
  subcommands_.emplace_back(sub, std::move(body));
  return sub;
}

void Tool::AddShardFlag(CLI::App* app, ShardSpec* spec) {
  app->add_option_function<std::string>(
         "--shard",
         [spec](const std::string& text) {
           auto parsed = ShardSpec::Parse(text);
           if (!parsed.ok()) throw CLI::ValidationError("--shard", parsed.status().message());
           *spec = *parsed;
         },
         "Process only part I of N (0-based, contiguous rows); merge parts with `shard cat`")
      ->type_name("I/N");
}

namespace {

// "--clips=a.arrow --k=6 ..." for the options of `app` (what was given, else the defaults).
std::string EffectiveOptions(const CLI::App& app) {
  std::string out;
  for (const CLI::Option* opt : app.get_options()) {
    const std::string name = opt->get_name(false, true);
    if (name.empty() || name == "--help" || name == "--help-all" || opt == app.get_version_ptr()) continue;
    std::string value;
    if (opt->count() > 0) {
      const auto& results = opt->results();
      for (size_t i = 0; i < results.size(); ++i) value += (i ? "," : "") + results[i];
      if (opt->get_type_size() == 0 && value.empty()) value = "true";
    } else {
      value = opt->get_default_str();
      if (value.empty()) continue;
    }
    std::string flag = opt->get_name();
    if (flag.rfind("--", 0) != 0) {
      for (const std::string& l : opt->get_lnames()) flag = "--" + l;
    }
    // A URL's credentials (an --endpoint's user:password@, ?key=) never reach the log.
    if (value.find("://") != std::string::npos) value = RedactUrl(value);
    // A negative flag given ("--no-agents", stored as false) is logged as given, not as "--no-agents=false".
    if (opt->count() > 0 && flag.rfind("--no-", 0) == 0 && value == "false") {
      out += (out.empty() ? "" : " ") + flag;
      continue;
    }
    out += (out.empty() ? "" : " ") + flag + "=" + value;
  }
  return out;
}

}  // namespace

int Tool::Run(int argc, char** argv) {
  try {
    app_.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app_.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app_.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app_.exit(e);
  } catch (const CLI::ParseError& e) {
    app_.exit(e);
    std::fprintf(stderr, "Run '%s --help' for usage.\n", name_.c_str());
    return kExitUsageError;
  }
  // Ctrl-C or a SIGTERM removes this process's temps before it ends (util/interrupt.h).
  InstallInterruptCleanup();
  if (quiet_) log::SetLevel(log::Level::kWarning);
  if (verbose_) log::SetLevel(log::Level::kDebug);

  std::function<Status()> body = main_body_;
  const CLI::App* chosen = &app_;
  for (auto& [sub, sub_body] : subcommands_) {
    if (sub->parsed()) {
      body = sub_body;
      chosen = sub;
    }
  }
  if (!body) {
    std::fprintf(stderr, "%s: a subcommand is required\n%s", name_.c_str(), app_.help().c_str());
    return kExitUsageError;
  }
  if (log_effective_options_) {
    std::string opts = EffectiveOptions(app_);
    if (chosen != &app_) opts = chosen->get_name() + " " + EffectiveOptions(*chosen) + (opts.empty() ? "" : " " + opts);
    log::Info("{} {}: {}", name_, kVersion, opts);
  }

  Status status;
  try {
    status = body();
  } catch (const std::exception& e) {
    // lib/ returns Status; this is the last guard against a library (JSON, torch, OpenCV) throwing.
    status = Status::Internal("unexpected exception: {}", e.what());
  }
  if (!status.ok()) {
    log::Error("{}", status.ToString());
    if (status.code() == StatusCode::kInvalidArgument) std::fprintf(stderr, "Run '%s --help' for usage.\n", name_.c_str());
  }
  return ExitCodeFor(status);
}

}  // namespace navidrive::cli
