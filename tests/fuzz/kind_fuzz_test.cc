// Every shard kind through every typed reader, built with ASan + UBSan: a valid shard of each
// declared kind (clips with every optional column, commands, reasons with the Navigator's action,
// actions, predictions as we write them and as other writers do, eval's per-clip metrics), in
// each codec, is mutated (bit flips, boundary values in int32 / int64 fields, truncations, NaN /
// Inf / 1e300 over float64 slots, invalid UTF-8 bytes) and each mutant goes through every reader
// the tools use, whatever kind it claims to be: ClipsReader (every view, CheckWaypoints),
// PredictionsReader, ReadTokenStrings, ReadReasons, ReadActions, eval's LoadClips /
// LoadPredictions / LoadTokenStrings, and the shard tool's validate, cat, stats and diff. Each
// must give a clear error naming the file, or data whose every value can be read; never a crash
// (the sanitizers abort the test on one). NAVIDRIVE_FUZZ_KIND_MUTANTS scales the budget (default
// 150 mutants per kind and codec); NAVIDRIVE_FUZZ_KIND_READERS picks readers by name.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <random>

#include "clip/clips_shard.h"
#include "clip/predictions_shard.h"
#include "clip/row_shards.h"
#include "common/clips_shard.h"
#include "eval/inputs.h"
#include "fuzz/mutate.h"
#include "shard/declared.h"
#include "shard/inspect.h"
#include "shard/reader.h"
#include "shard/writer.h"
#include "util/logging.h"

namespace navidrive::shard {
namespace {

namespace fs = std::filesystem;

std::string KindDir() {
  const fs::path base = fs::exists("/dev/shm") ? "/dev/shm" : fs::temp_directory_path();
  const auto dir = base / ("navidrive_kind_fuzz_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir.string();
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void Spill(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

int MutantsPerSeed() {
  const char* env = std::getenv("NAVIDRIVE_FUZZ_KIND_MUTANTS");
  return env ? std::max(1, std::atoi(env)) : 150;
}

// ---- seeds: one valid shard per kind, two record batches each, nulls where the kind allows ----

constexpr int kRows = 6;
constexpr int64_t kBatchRows = 4;

Status WriteClips(const std::string& path, Compression) {
  std::vector<test_common::ClipsShardRow> rows(kRows);
  for (int r = 0; r < kRows; ++r) {
    auto& row = rows[r];
    row.token = "tok" + std::to_string(r);
    row.scene_name = r < 3 ? "scene-0001" : "scene-0002";
    row.timestamp_us = 1531883530000000 + r * 500000;
    for (int k = 0; k < 12; ++k) row.wp_future[3 * k] = 2.0 * (k + 1), row.wp_future[3 * k + 1] = 0.1 * k * r;
    for (int k = 0; k < 4; ++k) row.wp_past[3 * k] = -2.0 * (4 - k);
    row.speed_mps = 4, row.accel_mps2 = {0.5, 0.1}, row.yaw_rate_rps = 0.01 * r;
    for (int c = 0; c < 6; ++c) {
      if (c != r % 6) row.image_paths[c] = "samples/CAM_" + std::to_string(c) + "/img" + std::to_string(r) + ".jpg";
    }
    for (int k = 0; k < 54; ++k) row.cam_intrinsic[k] = k % 4 == 0 ? 1266.4 : 0.5;
    for (int k = 0; k < 42; ++k) row.cam_extrinsic[k] = k % 7 == 3 ? 1.0 : 0.2;
    for (int a = 0; a < r % 3 + 1; ++a) {
      test_common::ClipsShardAgent agent;
      agent.frame = a;
      agent.x = 5.0 + a, agent.y = -1.0 * a;
      agent.instance_token = "inst" + std::to_string(a);
      row.agents.push_back(agent);
    }
  }
  test_common::ClipsShardColumns columns;
  columns.image_paths = columns.calibration = columns.agents = columns.keyframe_times = true;
  columns.producer = "kind-fuzz";
  return test_common::WriteClipsShard(path, rows, columns);
}

Result<std::unique_ptr<ShardWriter>> OpenDeclared(const std::string& path, const std::string& kind, Compression c,
                                                  std::vector<Field> extra = {}) {
  NAVI_ASSIGN_OR_RETURN(const DeclaredSchema* declared, FindDeclaredSchema(kind));
  Schema schema = declared->ToSchema();
  for (Field& f : extra) schema.fields.push_back(std::move(f));
  declared->BaseMetadata("kind-fuzz").StampOnto(&schema);
  return ShardWriter::Open(path, std::move(schema), WriterOptions{kBatchRows, c, -1});
}

Status WriteStrings(const std::string& path, const std::string& kind, const std::string& column, Compression c) {
  const bool reasons = kind == "reasons";
  std::vector<Field> extra;
  if (reasons) extra.push_back({"action", DataType::Utf8(), true, {}});
  NAVI_ASSIGN_OR_RETURN(auto w, OpenDeclared(path, kind, c, std::move(extra)));
  static const char* kCommands[] = {"Keep_Straight", "Slight_Left", "Hard_Right", "Decelerate_Stop"};
  for (int r = 0; r < kRows; ++r) {
    NAVI_RETURN_IF_ERROR(w->column<StringBuilder>("token").Append("tok" + std::to_string(r)));
    auto& value = w->column<StringBuilder>(column);
    if (reasons && r == 2) {
      value.AppendNull();  // text is nullable: no reasoning could be produced
    } else {
      NAVI_RETURN_IF_ERROR(value.Append(reasons ? "Perception: a car ahead. Action: keep lane. Reasoning: clear road."
                                           : kCommands[r % 4]));
    }
    if (reasons) NAVI_RETURN_IF_ERROR(w->column<StringBuilder>("action").Append(kCommands[r % 4]));
    NAVI_RETURN_IF_ERROR(w->EndRows(1));
  }
  return w->Finish();
}

Status WriteActions(const std::string& path, Compression c) {
  NAVI_ASSIGN_OR_RETURN(auto w, OpenDeclared(path, "actions", c));
  for (int r = 0; r < kRows; ++r) {
    NAVI_RETURN_IF_ERROR(w->column<StringBuilder>("token").Append("tok" + std::to_string(r)));
    auto& list = w->column<ListBuilder>("actions_future");
    list.Append();
    for (int k = 0; k < 11 + r % 2; ++k) {
      const double pair[2] = {0.1 * k, 0.001 * r};
      list.child_as<FixedSizeListBuilder>().AppendValues(pair);
    }
    NAVI_RETURN_IF_ERROR(w->EndRows(1));
  }
  return w->Finish();
}

// As driver-sft predict writes them (list<fixed_size_list<float64, 24>>), or as another writer
// might (list<list<float32>>, which the readers take too).
Status WritePredictions(const std::string& path, Compression c, bool float32_lists) {
  std::unique_ptr<ShardWriter> w;
  if (float32_lists) {  // and no navidrive metadata, as pyarrow or polars write it
    Schema s;
    s.fields.push_back({"token", DataType::Utf8(), true, {}});
    s.fields.push_back({"waypoints", DataType::List(DataType::List(DataType::Float32())), false, {}});
    NAVI_ASSIGN_OR_RETURN(w, ShardWriter::Open(path, std::move(s), WriterOptions{kBatchRows, c, -1}));
  } else {
    NAVI_ASSIGN_OR_RETURN(w, OpenDeclared(path, "predictions", c));
  }
  for (int r = 0; r < kRows; ++r) {
    NAVI_RETURN_IF_ERROR(w->column<StringBuilder>("token").Append("tok" + std::to_string(r)));
    auto& outer = w->column<ListBuilder>("waypoints");
    outer.Append();
    for (int k = 0; k < 3; ++k) {
      double xy[24];
      for (int i = 0; i < 12; ++i) xy[2 * i] = 2.0 * (i + 1) + 0.1 * k, xy[2 * i + 1] = 0.05 * k * r;
      if (float32_lists) {
        auto& inner = outer.child_as<ListBuilder>();
        inner.Append();
        for (double v : xy) inner.child_as<NumericBuilder<float>>().Append(static_cast<float>(v));
      } else {
        outer.child_as<FixedSizeListBuilder>().AppendValues(xy);
      }
    }
    NAVI_RETURN_IF_ERROR(w->EndRows(1));
  }
  return w->Finish();
}

// eval-l2's per_clip.arrow.
Status WriteMetrics(const std::string& path, Compression c) {
  NAVI_ASSIGN_OR_RETURN(auto w, OpenDeclared(path, "metrics", c));
  for (int r = 0; r < kRows; ++r) {
    NAVI_RETURN_IF_ERROR(w->column<StringBuilder>("token").Append("tok" + std::to_string(r / 2)));
    NAVI_RETURN_IF_ERROR(w->column<StringBuilder>("model").Append(r % 2 ? "cv" : "driver"));
    NAVI_RETURN_IF_ERROR(w->column<StringBuilder>("selection").Append("single"));
    double l2[12];
    for (int i = 0; i < 12; ++i) l2[i] = 0.1 * (i + 1) * (r + 1);
    w->column<FixedSizeListBuilder>("l2_m").AppendValues(l2);
    w->column<NumericBuilder<double>>("ade_m").Append(0.65 * (r + 1));
    w->column<NumericBuilder<double>>("fde_m").Append(1.2 * (r + 1));
    NAVI_RETURN_IF_ERROR(w->EndRows(1));
  }
  return w->Finish();
}

struct Seed {
  std::string kind;
  std::function<Status(const std::string&, Compression)> write;
};

const std::vector<Seed>& Seeds() {
  static const std::vector<Seed> seeds = {
      {"clips", WriteClips},
      {"commands", [](const std::string& p, Compression c) { return WriteStrings(p, "commands", "command", c); }},
      {"reasons", [](const std::string& p, Compression c) { return WriteStrings(p, "reasons", "text", c); }},
      {"actions", WriteActions},
      {"predictions", [](const std::string& p, Compression c) { return WritePredictions(p, c, false); }},
      {"predictions_float32", [](const std::string& p, Compression c) { return WritePredictions(p, c, true); }},
      {"metrics", WriteMetrics},
  };
  return seeds;
}

// ---- the readers: each returns the status it ended with, having touched every value it handed out ----

double g_sink = 0;  // values are summed into it so that every read is a real load

void TouchClipsBatch(const clip::ClipsBatch& b) {
  for (int64_t i = 0; i < b.num_rows; ++i) {
    g_sink += static_cast<double>(b.token[i].size() + b.scene_name[i].size() + b.ego_state_source[i].size());
    g_sink += static_cast<double>(b.timestamp_us[i]) + b.speed_mps[i] + b.yaw_rate_rps[i];
    for (const clip::Float64Rows* rows : {&b.wp_past, &b.wp_future, &b.accel_mps2}) {
      for (int k = 0; k < rows->width; ++k) g_sink += rows->at(i, k);
    }
    (void)clip::CheckWaypoints(b, b.wp_past, i);
    (void)clip::CheckWaypoints(b, b.wp_future, i);
    for (const auto* rows : {&b.ego_pose_world, &b.keyframe_time_s, &b.cam_intrinsic, &b.cam_extrinsic}) {
      if (!rows->has_value()) continue;
      for (int k = 0; k < (*rows)->width; ++k) g_sink += (*rows)->at(i, k);
    }
    for (const auto* s : {&b.scene_token, &b.location, &b.lidar_path}) {
      if (s->has_value()) g_sink += static_cast<double>((**s)[i].size());
    }
    if (b.image_paths) {
      for (int64_t k = 0; k < b.image_paths->size(i); ++k) g_sink += static_cast<double>(b.image_paths->entry(i, k).size());
      for (int k = 0; k < 6; ++k) g_sink += b.image_paths->camera(i, k).has_value();
    }
    if (b.agents) {
      const clip::AgentsView& a = *b.agents;
      for (int64_t j = a.list.begin(i); j < a.list.end(i); ++j) {
        g_sink += a.frame[j] + a.x[j] + a.y[j] + a.z[j] + a.width[j] + a.length[j] + a.height[j] + a.yaw[j] +
                  a.visibility[j] + static_cast<double>(a.instance_token[j].size() + a.category[j].size());
      }
    }
  }
}

Status ReadClips(const std::string& path, const std::string&) {
  NAVI_ASSIGN_OR_RETURN(auto reader, clip::ClipsReader::Open(path));
  for (int b = 0; b < reader->num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(clip::ClipsBatch batch, reader->ReadBatch(b));
    TouchClipsBatch(batch);
  }
  const auto tokens = reader->ReadTokens();
  return tokens.ok() ? Status::Ok() : tokens.status();
}

Status ReadPredictions(const std::string& path, const std::string&) {
  NAVI_ASSIGN_OR_RETURN(auto reader, clip::PredictionsReader::Open(path));
  for (int b = 0; b < reader->num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(clip::PredictionsBatch batch, reader->ReadBatch(b));
    const clip::CandidateLists& w = batch.waypoints;
    for (int64_t i = 0; i < batch.num_rows; ++i) {
      g_sink += static_cast<double>(batch.token[i].size());
      for (int64_t c = w.outer.begin(i); c < w.outer.end(i); ++c) {
        for (int64_t v = w.begin(c); v < w.begin(c) + w.size(c); ++v) g_sink += w.values[v];
      }
    }
  }
  const auto tokens = reader->ReadTokens();
  return tokens.ok() ? Status::Ok() : tokens.status();
}

// (A named Result each: GCC's -O1 under the sanitizers warns of a temporary's status otherwise.)
Status ReadCommands(const std::string& path, const std::string&) {
  const auto declared = clip::ReadTokenStrings(path, "commands", "command");
  if (!declared.ok()) return declared.status();
  const auto any = clip::ReadTokenStrings(path, "commands", "command", clip::KindCheck::kWarn);
  return any.ok() ? Status::Ok() : any.status();
}

Status ReadReasons(const std::string& path, const std::string&) {
  const auto rows = clip::ReadReasons(path);
  return rows.ok() ? Status::Ok() : rows.status();
}

Status ReadActions(const std::string& path, const std::string&) {
  NAVI_ASSIGN_OR_RETURN(clip::ActionRows rows, clip::ReadActions(path));
  for (const auto& pairs : rows.pairs) {
    for (const auto& p : pairs) g_sink += p[0] + p[1];
  }
  return Status::Ok();
}

// eval-l2 and driver-sft score: the clips table, then the predictions scored against the seed clips.
Status EvalLoadClips(const std::string& path, const std::string&) {
  const auto table = eval::LoadClips(path);
  return table.ok() ? Status::Ok() : table.status();
}

Status EvalLoadPredictions(const std::string& path, const std::string& seed_dir) {
  static const auto clips = eval::LoadClips(seed_dir + "/clips_none.arrow");
  if (!clips.ok()) return Status::Internal("seed clips: {}", clips.status().ToString());
  NAVI_ASSIGN_OR_RETURN(eval::PredictionSet set, eval::LoadPredictions(path, "model", *clips, {}));
  for (double v : set.xy) g_sink += v;
  return Status::Ok();
}

Status EvalLoadCommands(const std::string& path, const std::string&) {
  const auto map = eval::LoadTokenStrings(path, "commands", "command");
  return map.ok() ? Status::Ok() : map.status();
}

Status EvalLoadReasons(const std::string& path, const std::string&) {
  const auto map = eval::LoadTokenStrings(path, "reasons", "text");
  return map.ok() ? Status::Ok() : map.status();
}

// The shard tool: validate, cat (JSON Lines and CSV), stats, and diff against the seed.
Status ShardValidate(const std::string& path, const std::string&) {
  const auto summary = ValidateShard(path);
  return summary.ok() ? Status::Ok() : summary.status();
}

Status ShardCatStats(const std::string& path, const std::string&) {
  NAVI_ASSIGN_OR_RETURN(auto reader, ShardReader::Open(path, ReaderOptions{true}));
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> null(std::fopen("/dev/null", "w"), &std::fclose);
  NAVI_RETURN_IF_ERROR(DumpRows(*reader, DumpOptions{}, null.get()));
  DumpOptions csv;
  csv.format = RowFormat::kCsv;
  NAVI_RETURN_IF_ERROR(DumpRows(*reader, csv, null.get()));
  const auto stats = ComputeStats(*reader);
  return stats.ok() ? Status::Ok() : stats.status();
}

Status ShardDiff(const std::string& path, const std::string& seed_path) {
  NAVI_ASSIGN_OR_RETURN(auto seed, ShardReader::Open(seed_path));
  NAVI_ASSIGN_OR_RETURN(auto reader, ShardReader::Open(path, ReaderOptions{true}));
  DiffOptions o;
  o.metadata = true;
  const auto diff = DiffShards(*seed, *reader, o);
  return diff.ok() ? Status::Ok() : diff.status();
}

struct NamedReader {
  const char* name;
  Status (*read)(const std::string& path, const std::string& context);
  bool wants_seed_path;  // context is the seed shard itself, not the seed directory
};

constexpr NamedReader kReaders[] = {
    {"ClipsReader", ReadClips, false},
    {"PredictionsReader", ReadPredictions, false},
    {"ReadTokenStrings(commands)", ReadCommands, false},
    {"ReadReasons", ReadReasons, false},
    {"ReadActions", ReadActions, false},
    {"eval::LoadClips", EvalLoadClips, false},
    {"eval::LoadPredictions", EvalLoadPredictions, false},
    {"eval::LoadTokenStrings(cmd)", EvalLoadCommands, false},
    {"eval::LoadTokenStrings(rsn)", EvalLoadReasons, false},
    {"shard validate", ShardValidate, false},
    {"shard cat/stats", ShardCatStats, false},
    {"shard diff", ShardDiff, true},
};

struct Tally {
  int64_t ok = 0, refused = 0;
};

// What must never happen, kept for the report: an error that does not name the file, or an
// exception out of a reader (std::bad_alloc from a row count the file cannot back, ...), which
// ends a tool with SIGABRT. The mutant is kept beside the report to replay it.
struct Findings {
  std::vector<std::string> lines;
  void Add(const std::string& dir, const std::string& mutant, const std::string& what) {
    const std::string kept = dir + "/finding_" + std::to_string(lines.size()) + ".arrow";
    std::error_code ec;
    fs::copy_file(mutant, kept, fs::copy_options::overwrite_existing, ec);
    lines.push_back(what + " (mutant kept as " + kept + ")");
  }
};

// NAVIDRIVE_FUZZ_KIND_READERS=NAME,NAME... runs only those readers (to replay one finding).
bool Selected(const NamedReader& r) {
  const char* env = std::getenv("NAVIDRIVE_FUZZ_KIND_READERS");
  if (env == nullptr || *env == '\0') return true;
  const std::string list = std::string(",") + env + ",";
  return list.find(std::string(",") + r.name + ",") != std::string::npos;
}

// One mutant through every reader.
void ProbeAll(const std::string& path, const std::string& seed_path, const std::string& dir, const std::string& label,
              std::map<std::string, Tally>* per_reader, Findings* findings) {
  for (const NamedReader& r : kReaders) {
    if (!Selected(r)) continue;
    Status st;
    try {
      st = r.read(path, r.wants_seed_path ? seed_path : dir);
    } catch (const std::exception& e) {
      findings->Add(dir, path, std::string(r.name) + " on " + label + " threw " + e.what());
      continue;
    }
    if (st.ok()) {
      ++(*per_reader)[r.name].ok;
      continue;
    }
    ++(*per_reader)[r.name].refused;
    if (st.message().find(path) == std::string::npos) {
      findings->Add(dir, path, std::string(r.name) + " on " + label + ": the error does not name the file: " +
                                   st.ToString());
    }
  }
}

class KindFuzz : public ::testing::TestWithParam<Compression> {};

// Every reader on every mutant of every kind: an error names the mutant's path; a success read
// every value it handed out. Per reader the outcomes are counted and printed.
TEST_P(KindFuzz, EveryKindThroughEveryReader) {
  const std::string dir = KindDir();
  const Compression codec = GetParam();
  const log::Level level = log::GetLevel();
  log::SetLevel(log::Level::kQuiet);  // the kWarn readers log every kind they are not
  // The seed clips eval::LoadPredictions scores against, uncompressed.
  ASSERT_TRUE(WriteClips(dir + "/clips_none.arrow", Compression::kNone).ok());
  std::map<std::string, Tally> per_reader;
  Findings findings;
  const int mutants = MutantsPerSeed();
  for (const Seed& seed : Seeds()) {
    const std::string seed_path = dir + "/seed_" + seed.kind + "_" + CompressionName(codec) + ".arrow";
    const Status written = seed.write(seed_path, codec);
    ASSERT_TRUE(written.ok()) << seed.kind << ": " << written.ToString();
    ASSERT_TRUE(ValidateShard(seed_path).ok()) << seed.kind << " seed is not valid";
    const std::string bytes = Slurp(seed_path);
    const fuzz::MutationSites sites(bytes);
    std::mt19937_64 rng(std::hash<std::string>{}(seed.kind) ^ (20261217 + static_cast<int>(codec)));
    const std::string path = dir + "/mutant_" + seed.kind + ".arrow";
    for (int it = 0; it < mutants; ++it) {
      const auto m = static_cast<fuzz::Mutation>(it % fuzz::kNumBinaryMutations);
      Spill(path, fuzz::Mutate(bytes, m, sites, rng));
      ProbeAll(path, seed_path, dir,
               "a " + seed.kind + " mutant (" + fuzz::MutationName(m) + ", #" + std::to_string(it) + ")", &per_reader,
               &findings);
    }
  }
  log::SetLevel(level);
  int64_t runs = 0;
  for (const auto& [name, t] : per_reader) {
    std::printf("  %-30s %6lld read whole, %6lld refused naming the file\n", name.c_str(),
                static_cast<long long>(t.ok), static_cast<long long>(t.refused));
    runs += t.ok + t.refused;
  }
  std::printf("%s: %zu kinds x %d mutants through %zu readers: %lld reads, %zu findings\n", CompressionName(codec),
              Seeds().size(), mutants, std::size(kReaders), static_cast<long long>(runs), findings.lines.size());
  for (size_t i = 0; i < std::min<size_t>(findings.lines.size(), 20); ++i) ADD_FAILURE() << findings.lines[i];
  // Each reader read some mutants whole (NaN over a coordinate, a flipped bit in a value), so the
  // mutants reach past the header checks.
  for (const NamedReader& r : kReaders) {
    if (!Selected(r)) continue;
    EXPECT_GT(per_reader[r.name].ok, 0) << r.name << " never read a mutant whole";
  }
  if (findings.lines.empty()) fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Codecs, KindFuzz,
                         ::testing::Values(Compression::kNone, Compression::kZstd, Compression::kLz4Frame),
                         [](const auto& info) { return std::string(CompressionName(info.param)); });

}  // namespace
}  // namespace navidrive::shard
