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

  std::string path;
  std::string declared_kind;
  CLI::App* schema_cmd = tool.AddSubcommand("schema", "Print columns, types and metadata of a shard", [&]() -> Status {
    if (!declared_kind.empty()) {
      NAVI_ASSIGN_OR_RETURN(const DeclaredSchema* d, FindDeclaredSchema(declared_kind));
      std::printf("%s v%d: %s\n", d->name.c_str(), d->version, d->description.c_str());
      for (const DeclaredColumn& c : d->columns) {
        std::printf("  %-18s %-36s%s%s%s\n      %s\n", c.name.c_str(), c.type.ToString().c_str(),
                    c.nullable ? "" : " not null", c.unit.empty() ? "" : ("  [" + c.unit + "]").c_str(),
                    c.frame.empty() ? "" : ("  frame: " + c.frame).c_str(), c.description.c_str());
      }
      return Status::Ok();
    }
    if (path.empty()) return Status::InvalidArgument("schema: give a shard file or --declared KIND");
    NAVI_ASSIGN_OR_RETURN(auto reader, ShardReader::Open(path));
    std::printf("%s", reader->schema().ToString().c_str());
    for (const auto& [k, v] : reader->schema().metadata) std::printf("# %s = %s\n", k.c_str(), v.c_str());
    return Status::Ok();
  });
  schema_cmd->add_option("file", path, "Shard file");
  std::string declared_help = "Print the declared schema of a shard kind instead (";
  for (const DeclaredSchema& d : DeclaredSchemas()) declared_help += d.name + (&d == &DeclaredSchemas().back() ? ")" : ", ");
  schema_cmd->add_option("--declared", declared_kind, declared_help)->type_name("KIND");

  int64_t head_rows = 10;
  std::string head_format = "jsonl";
  // Rows printed as JSON or CSV must be text: an invalid UTF-8 string is refused, naming its row.
  ReaderOptions text_rows;
  text_rows.check_utf8 = true;
  CLI::App* head_cmd = tool.AddSubcommand("head", "Print the first rows", [&]() -> Status {
    NAVI_ASSIGN_OR_RETURN(auto reader, ShardReader::Open(path, text_rows));
    DumpOptions o;
    o.format = head_format == "csv" ? RowFormat::kCsv : RowFormat::kJsonl;
    o.limit = head_rows;
    return DumpRows(*reader, o, stdout);
  });
  head_cmd->add_option("file", path, "Shard file")->required();
  head_cmd->add_option("-n,--rows", head_rows, "Number of rows")->capture_default_str()->check(kNonNegative);
  head_cmd->add_option("--format", head_format, "jsonl or csv")->capture_default_str()->check(CLI::IsMember({"jsonl", "csv"}));

  std::vector<std::string> cat_files;
  std::string cat_format = "jsonl";
  std::string cat_out;
  std::string cat_compression = "none";
  int64_t cat_batch_rows = WriterOptions{}.batch_rows;
  int64_t cat_offset = 0;
  int64_t cat_limit = -1;
  bool cat_union = false;
  CLI::App* cat_cmd = tool.AddSubcommand(
      "cat", "Print rows as JSON lines or CSV, or with --out concatenate shards into one", [&]() -> Status {
        if (!cat_out.empty()) {
          if (cat_offset != 0 || cat_limit != -1) {
            return Status::InvalidArgument("--offset and --limit choose rows to print; --out writes every row of "
                                           "every file (drop them, or print the rows instead)");
          }
          std::vector<FlagPath> inputs;
          for (const std::string& f : cat_files) inputs.push_back({"input", f});
          NAVI_RETURN_IF_ERROR(CheckOutputsDistinct({{"--out", cat_out}}, inputs));
          WriterOptions o;
          o.batch_rows = cat_batch_rows;
          NAVI_ASSIGN_OR_RETURN(o.compression, ParseCompression(cat_compression));
          NAVI_RETURN_IF_ERROR(cat_union ? UnionShards(cat_files, cat_out, o) : ConcatShards(cat_files, cat_out, o));
          log::Info("wrote {} from {} shards", cat_out, cat_files.size());
          return Status::Ok();
        }
        DumpOptions o;
        o.format = cat_format == "csv" ? RowFormat::kCsv : RowFormat::kJsonl;
        o.offset = cat_offset;
        o.limit = cat_limit;
        for (size_t i = 0; i < cat_files.size(); ++i) {
          NAVI_ASSIGN_OR_RETURN(auto reader, ShardReader::Open(cat_files[i], text_rows));
          o.header = i == 0;
          NAVI_RETURN_IF_ERROR(DumpRows(*reader, o, stdout));
        }
        return Status::Ok();
      });
  cat_cmd->add_option("files", cat_files, "Shard files")->required();
  cat_cmd->add_option("--format", cat_format, "jsonl or csv")->capture_default_str()->check(CLI::IsMember({"jsonl", "csv"}));
  cat_cmd->add_option("--offset", cat_offset, "Skip this many rows (of each file)")->check(kNonNegative);
  cat_cmd->add_option("--limit", cat_limit, "At most this many rows (of each file); -1 for all")->capture_default_str();
  cat_cmd->add_option("--out", cat_out, "Write the concatenation of the files as one shard here instead");
  cat_cmd->add_flag("--union", cat_union,
                    "With --out: join shards of different runs (same columns and kind, no shared token); the "
                    "output lists each source's metadata under navidrive.union_sources");
  cat_cmd->add_option("--compression", cat_compression, "With --out: none, zstd or lz4")->capture_default_str();
  cat_cmd->add_option("--batch-rows", cat_batch_rows, "With --out: rows per record batch")->capture_default_str();

  CLI::App* stats_cmd = tool.AddSubcommand("stats", "Rows, per-column nulls and min/max", [&]() -> Status {
    NAVI_ASSIGN_OR_RETURN(auto reader, ShardReader::Open(path));
    NAVI_ASSIGN_OR_RETURN(std::string text, ComputeStats(*reader));
    std::printf("%s", text.c_str());
    return Status::Ok();
  });
  stats_cmd->add_option("file", path, "Shard file")->required();

  std::vector<std::string> validate_files;
  CLI::App* validate_cmd = tool.AddSubcommand(
      "validate", "Check every offset, length, UTF-8 string and null count, and the declared schema", [&]() -> Status {
        for (const std::string& f : validate_files) {
          NAVI_ASSIGN_OR_RETURN(std::string line, ValidateShard(f));
          std::printf("%s\n", line.c_str());
        }
        return Status::Ok();
      });
  validate_cmd->add_option("files", validate_files, "Shard files")->required();

  std::string diff_a, diff_b;
  DiffOptions diff_options;
  int diff_exit = 0;
  CLI::App* diff_cmd = tool.AddSubcommand("diff", "Row- and column-level differences (exit 1 when they differ)",
                                          [&]() -> Status {
                                            NAVI_ASSIGN_OR_RETURN(auto a, ShardReader::Open(diff_a));
                                            NAVI_ASSIGN_OR_RETURN(auto b, ShardReader::Open(diff_b));
                                            NAVI_ASSIGN_OR_RETURN(DiffResult d, DiffShards(*a, *b, diff_options));
                                            std::printf("%s", d.report.c_str());
                                            diff_exit = d.equal ? 0 : 1;
                                            return Status::Ok();
                                          });
  diff_cmd->add_option("a", diff_a, "First shard")->required();
  diff_cmd->add_option("b", diff_b, "Second shard")->required();
  diff_cmd->add_option("--abs-tol", diff_options.abs_tolerance, "Absolute float tolerance")->capture_default_str()
      ->check(kNonNegative);
  diff_cmd->add_option("--rel-tol", diff_options.rel_tolerance, "Relative float tolerance")->capture_default_str()
      ->check(kNonNegative);
  diff_cmd->add_option("--max-reported", diff_options.max_reported, "Differing cells listed")->capture_default_str();
  diff_cmd->add_flag("--metadata", diff_options.metadata, "Also compare schema metadata");

  tool.app().require_subcommand(1);
  const int rc = tool.Run(argc, argv);
  return rc != 0 ? rc : diff_exit;
}
