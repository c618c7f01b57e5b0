// shard: look inside navidrive shards (Arrow IPC files) for per-stage debugging.
#include <cstdio>

#include "shard/declared.h"
#include "shard/inspect.h"
#include "shard/reader.h"
#include "util/cli.h"
#include "util/file.h"
#include "util/logging.h"

using namespace navidrive;
using namespace navidrive::shard;

namespace {

// CLI11's own range checks print DBL_MAX in full; this one says what is wrong.
const CLI::Validator kNonNegative(
    [](const std::string& text) -> std::string {
      double v = 0;
      if (!CLI::detail::lexical_cast(text, v) || !(v >= 0)) return "must be a number >= 0, got " + text;
      return "";
    },
    ">= 0");

// Rows printed as JSON or CSV must be text: an invalid UTF-8 string is refused, naming its row.
ReaderOptions TextRows() {
  ReaderOptions options;
  options.check_utf8 = true;
  return options;
}

RowFormat ParseRowFormat(const std::string& name) { return name == "csv" ? RowFormat::kCsv : RowFormat::kJsonl; }

// ---- schema ----

struct SchemaOptions {
  std::string path;
  std::string declared_kind;  // print this declared schema instead of a file's
};

Status PrintDeclaredSchema(const std::string& kind) {
  NAVI_ASSIGN_OR_RETURN(const DeclaredSchema* d, FindDeclaredSchema(kind));
  std::printf("%s v%d: %s\n", d->name.c_str(), d->version, d->description.c_str());
  for (const DeclaredColumn& c : d->columns) {
    std::printf("  %-18s %-36s%s%s%s\n      %s\n", c.name.c_str(), c.type.ToString().c_str(),
                c.nullable ? "" : " not null", c.unit.empty() ? "" : ("  [" + c.unit + "]").c_str(),
                c.frame.empty() ? "" : ("  frame: " + c.frame).c_str(), c.description.c_str());
  }
  return Status::Ok();
}

Status PrintSchema(const SchemaOptions& o) {
  if (!o.declared_kind.empty()) return PrintDeclaredSchema(o.declared_kind);
  if (o.path.empty()) return Status::InvalidArgument("schema: give a shard file or --declared KIND");
  NAVI_ASSIGN_OR_RETURN(auto reader, ShardReader::Open(o.path));
  std::printf("%s", reader->schema().ToString().c_str());
  for (const auto& [k, v] : reader->schema().metadata) std::printf("# %s = %s\n", k.c_str(), v.c_str());
  return Status::Ok();
}

void AddSchema(cli::Tool& tool, SchemaOptions* o) {
  CLI::App* cmd = tool.AddSubcommand("schema", "Print columns, types and metadata of a shard",
                                     [o]() -> Status { return PrintSchema(*o); });
  cmd->add_option("file", o->path, "Shard file");
  std::string declared_help = "Print the declared schema of a shard kind instead (";
  for (const DeclaredSchema& d : DeclaredSchemas()) declared_help += d.name + (&d == &DeclaredSchemas().back() ? ")" : ", ");
  cmd->add_option("--declared", o->declared_kind, declared_help)->type_name("KIND");
}

// ---- head ----

struct HeadOptions {
  std::string path;
  int64_t rows = 10;
  std::string format = "jsonl";
};

Status PrintHead(const HeadOptions& o) {
  NAVI_ASSIGN_OR_RETURN(auto reader, ShardReader::Open(o.path, TextRows()));
  DumpOptions dump;
  dump.format = ParseRowFormat(o.format);
  dump.limit = o.rows;
  return DumpRows(*reader, dump, stdout);
}

void AddHead(cli::Tool& tool, HeadOptions* o) {
  CLI::App* cmd = tool.AddSubcommand("head", "Print the first rows", [o]() -> Status { return PrintHead(*o); });
  cmd->add_option("file", o->path, "Shard file")->required();
  cmd->add_option("-n,--rows", o->rows, "Number of rows")->capture_default_str()->check(kNonNegative);
  cmd->add_option("--format", o->format, "jsonl or csv")->capture_default_str()->check(CLI::IsMember({"jsonl", "csv"}));
}

// ---- cat ----

struct CatOptions {
  std::vector<std::string> files;
  std::string format = "jsonl";
  std::string out;  // write one shard here instead of printing rows
  std::string compression = "none";
  int64_t batch_rows = WriterOptions{}.batch_rows;
  int64_t offset = 0;
  int64_t limit = -1;
  bool union_runs = false;
  bool common_columns = false;  // --union only: keep the columns every file has
  // The flags given on the command line, of those that apply to one mode only.
  std::vector<std::string> print_flags;  // --format, --offset, --limit
  std::vector<std::string> out_flags;    // --union, --common-columns, --compression, --batch-rows
  Status Check() const;
};

// A flag of the other mode is a usage error naming both, never silently ignored.
Status CatOptions::Check() const {
  if (limit < -1) return Status::InvalidArgument("--limit must be -1 (all rows) or >= 0, not {}", limit);
  if (!out.empty() && !print_flags.empty()) {
    return Status::InvalidArgument("{} chooses how rows are printed; --out writes every row of every file as a "
                                   "shard (drop {}, or print the rows instead)",
                                   print_flags.front(), print_flags.front());
  }
  if (common_columns && !union_runs) {
    return Status::InvalidArgument("--common-columns joins shards of different columns, a --union of runs (add "
                                   "--union, or drop --common-columns)");
  }
  if (out.empty() && !out_flags.empty()) {
    return Status::InvalidArgument("{} applies to the shard --out writes; without --out the rows are printed (give "
                                   "--out FILE, or drop {})",
                                   out_flags.front(), out_flags.front());
  }
  return Status::Ok();
}

Status WriteCat(const CatOptions& o) {
  std::vector<FlagPath> inputs;
  for (const std::string& f : o.files) inputs.push_back({"input", f});
  NAVI_RETURN_IF_ERROR(CheckOutputsDistinct({{"--out", o.out}}, inputs));
  WriterOptions writer;
  writer.batch_rows = o.batch_rows;
  NAVI_ASSIGN_OR_RETURN(writer.compression, ParseCompression(o.compression));
  NAVI_RETURN_IF_ERROR(o.union_runs ? UnionShards(o.files, o.out, writer, o.common_columns)
                                     : ConcatShards(o.files, o.out, writer));
  log::Info("wrote {} from {} shards", o.out, o.files.size());
  return Status::Ok();
}

Status PrintCat(const CatOptions& o) {
  NAVI_RETURN_IF_ERROR(o.Check());
  if (!o.out.empty()) return WriteCat(o);
  DumpOptions dump;
  dump.format = ParseRowFormat(o.format);
  dump.offset = o.offset;
  dump.limit = o.limit;
  for (size_t i = 0; i < o.files.size(); ++i) {
    NAVI_ASSIGN_OR_RETURN(auto reader, ShardReader::Open(o.files[i], TextRows()));
    dump.header = i == 0;
    NAVI_RETURN_IF_ERROR(DumpRows(*reader, dump, stdout));
  }
  return Status::Ok();
}

void AddCat(cli::Tool& tool, CatOptions* o) {
  CLI::App* cmd = tool.AddSubcommand(
      "cat", "Print rows as JSON lines or CSV, or with --out concatenate shards into one",
      [o]() -> Status { return PrintCat(*o); });
  cmd->add_option("files", o->files, "Shard files")->required();
  cmd->add_option("--format", o->format, "jsonl or csv")->capture_default_str()->check(CLI::IsMember({"jsonl", "csv"}));
  cmd->add_option("--offset", o->offset, "Skip this many rows (of each file)")->check(kNonNegative);
  cmd->add_option("--limit", o->limit, "At most this many rows (of each file); -1 for all")->capture_default_str();
  cmd->add_option("--out", o->out, "Write the concatenation of the files as one shard here instead");
  cmd->add_flag("--union", o->union_runs,
                "With --out: join shards of different runs (same columns and kind, no shared token); the "
                "output lists each source's metadata under navidrive.union_sources");
  cmd->add_flag("--common-columns", o->common_columns,
                "With --union: the files' columns may differ; keep the first file's columns that every file has "
                "with the same type (e.g. nusc-slice's clips with import-navidrive's), logging the others");
  cmd->add_option("--compression", o->compression, "With --out: none, zstd or lz4")->capture_default_str();
  cmd->add_option("--batch-rows", o->batch_rows, "With --out: rows per record batch")->capture_default_str();
  cmd->parse_complete_callback([o, cmd] {
    for (const char* flag : {"--format", "--offset", "--limit"}) {
      if (cmd->count(flag) > 0) o->print_flags.emplace_back(flag);
    }
    for (const char* flag : {"--union", "--common-columns", "--compression", "--batch-rows"}) {
      if (cmd->count(flag) > 0) o->out_flags.emplace_back(flag);
    }
  });
}

// ---- stats, validate ----

Status PrintStats(const std::string& path) {
  NAVI_ASSIGN_OR_RETURN(auto reader, ShardReader::Open(path));
  NAVI_ASSIGN_OR_RETURN(std::string text, ComputeStats(*reader));
  std::printf("%s", text.c_str());
  return Status::Ok();
}

void AddStats(cli::Tool& tool, std::string* path) {
  CLI::App* cmd = tool.AddSubcommand("stats", "Rows, per-column nulls and min/max",
                                     [path]() -> Status { return PrintStats(*path); });
  cmd->add_option("file", *path, "Shard file")->required();
}

Status PrintValidation(const std::vector<std::string>& files) {
  for (const std::string& f : files) {
    NAVI_ASSIGN_OR_RETURN(std::string line, ValidateShard(f));
    std::printf("%s\n", line.c_str());
  }
  return Status::Ok();
}

void AddValidate(cli::Tool& tool, std::vector<std::string>* files) {
  CLI::App* cmd = tool.AddSubcommand("validate",
                                     "Check every offset, length, UTF-8 string and null count, and the declared schema",
                                     [files]() -> Status { return PrintValidation(*files); });
  cmd->add_option("files", *files, "Shard files")->required();
}

// ---- diff ----

struct DiffCommand {
  std::string a, b;
  DiffOptions options;
  int exit_code = 0;  // 1 when the shards differ
};

Status PrintDiff(DiffCommand* d) {
  NAVI_ASSIGN_OR_RETURN(auto a, ShardReader::Open(d->a));
  NAVI_ASSIGN_OR_RETURN(auto b, ShardReader::Open(d->b));
  NAVI_ASSIGN_OR_RETURN(DiffResult result, DiffShards(*a, *b, d->options));
  std::printf("%s", result.report.c_str());
  d->exit_code = result.equal ? 0 : 1;
  return Status::Ok();
}

void AddDiff(cli::Tool& tool, DiffCommand* d) {
  CLI::App* cmd = tool.AddSubcommand("diff", "Row- and column-level differences (exit 1 when they differ)",
                                     [d]() -> Status { return PrintDiff(d); });
  cmd->add_option("a", d->a, "First shard")->required();
  cmd->add_option("b", d->b, "Second shard")->required();
  cmd->add_option("--abs-tol", d->options.abs_tolerance, "Absolute float tolerance")->capture_default_str()
      ->check(kNonNegative);
  cmd->add_option("--rel-tol", d->options.rel_tolerance, "Relative float tolerance")->capture_default_str()
      ->check(kNonNegative);
  cmd->add_option("--max-reported", d->options.max_reported, "Differing cells listed")->capture_default_str();
  cmd->add_flag("--metadata", d->options.metadata, "Also compare schema metadata");
}

}  // namespace

int main(int argc, char** argv) {
  cli::Tool tool("shard",
                 "Inspect navidrive shards (Arrow IPC / Feather V2 files): schema, rows, statistics, validation, "
                 "diffs, and concatenation of --shard parts.\n"
                 "Examples:\n"
                 "  shard schema clips.arrow\n"
                 "  shard head -n 3 clips.arrow\n"
                 "  shard cat --format csv commands.arrow > commands.csv\n"
                 "  shard diff --abs-tol 1e-6 run1/clips.arrow run2/clips.arrow\n"
                 "  shard cat --out clips.arrow part0.arrow part1.arrow part2.arrow part3.arrow");
  SchemaOptions schema;
  HeadOptions head;
  CatOptions cat;
  std::string stats_path;
  std::vector<std::string> validate_files;
  DiffCommand diff;
  AddSchema(tool, &schema);
  AddHead(tool, &head);
  AddCat(tool, &cat);
  AddStats(tool, &stats_path);
  AddValidate(tool, &validate_files);
  AddDiff(tool, &diff);
  tool.app().require_subcommand(1);
  const int rc = tool.Run(argc, argv);
  return rc != 0 ? rc : diff.exit_code;
}
