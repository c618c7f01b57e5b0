// RunEval end to end on hand-made shards: metrics.json keys and values, labels, exclusions,
// collision masking, breakdowns and paired comparisons in report.json.
#include <sys/wait.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "eval/internal/report_table.h"
#include "eval/report.h"
#include "shard/declared.h"
#include "shard/reader.h"
#include "shard/writer.h"
#include "test_clips.h"
#include "util/file.h"

namespace navidrive::eval {
namespace {

using nlohmann::json;
using testing::Ramp;
using testing::Straight;
using testing::TestClip;
using testing::TestPrediction;

json ReadJson(const std::string& path) {
  auto s = ReadFileToString(path);
  EXPECT_TRUE(s.ok()) << path;
  return json::parse(s.ok() ? *s : "{}");
}

Status WriteCommands(const std::string& path, const std::vector<std::pair<std::string, std::string>>& rows) {
  NAVI_ASSIGN_OR_RETURN(const shard::DeclaredSchema* d, shard::FindDeclaredSchema("commands"));
  shard::Schema s = d->ToSchema();
  NAVI_ASSIGN_OR_RETURN(auto w, shard::ShardWriter::Open(path, s));
  for (const auto& [t, c] : rows) {
    NAVI_RETURN_IF_ERROR(w->column<shard::StringBuilder>("token").Append(t));
    NAVI_RETURN_IF_ERROR(w->column<shard::StringBuilder>("command").Append(c));
    NAVI_RETURN_IF_ERROR(w->EndRows(1));
  }
  return w->Finish();
}

class ReportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::TempDir("eval_report");
    // Two clips, ground truth straight at 2 m/s: waypoint i at (i + 1, 0); ego state 2 m/s, so cv
    // is exact. Clip b has an agent sitting on the ground truth's waypoint 5 at frame 6 (the
    // ground truth collides there: masked) and one on the lateral offset y = 2 at frame 2.
    TestClip a, b;
    a.token = "a";
    a.scene = "scene-A";
    a.gt = Straight(2.0);
    a.speed = 2.0;
    b = a;
    b.token = "b";
    b.scene = "scene-B";
    b.agents = {{6, 6.0, 0.0}, {2, 2.0, 2.0, 0.8, 1.8, 4.5, 1.6, 0.0}};
    ASSERT_TRUE(testing::WriteTestClips(dir_ + "/clips.arrow", {a, b}).ok());
    // Predictions, K = 2:
    //  a: cand0 = gt + (0, 1)   [ADE 1],   cand1 = gt + (0, 0.5) [ADE 0.5] -> min-ADE picks cand1
    //  b: cand0 = gt + (0, 2)   [ADE 2],   cand1 = gt + (0, 3)   [ADE 3]   -> min-ADE picks cand0
    //  c: not in the clips (excluded, counted)
    auto shifted = [](double dy) {
      std::vector<double> v(24);
      const auto g = Straight(2.0);
      for (int i = 0; i < 24; ++i) v[i] = g[i] + (i % 2 ? dy : 0);
      return v;
    };
    std::vector<TestPrediction> rows = {
        {"a", {shifted(1), shifted(0.5)}}, {"b", {shifted(2), shifted(3)}}, {"c", {shifted(0), shifted(0)}}};
    ASSERT_TRUE(testing::WriteTestPredictions(dir_ + "/model.arrow", rows).ok());
    ASSERT_TRUE(WriteCommands(dir_ + "/commands.arrow", {{"a", "Keep_Straight"}, {"b", "Slight_Left"}}).ok());
  }
  EvalOptions Options() const {
    EvalOptions o;
    o.clips_path = dir_ + "/clips.arrow";
    o.predictions_paths = {dir_ + "/model.arrow"};
    o.commands_path = dir_ + "/commands.arrow";
    o.out_dir = dir_ + "/report";
    o.bootstrap_resamples = 200;
    o.figures = false;
    return o;
  }
  std::string dir_;
};

// Candidates testing::Ramp(s), off the straight truth laterally by s (i + 1) at waypoint i: every metric
// has its own value: with mean scale S over the clips, the at-time L2 at t (waypoint 2t - 1) is
// 2 S t, the averaged L2 up to waypoint k is S (k + 2) / 2, ADE = 6.5 S and FDE = 12 S.
//   a: cand0 s = 0.2 (ADE 1.3), cand1 s = 0.1 (ADE 0.65) -> min-ADE picks cand1
//   b: cand0 s = 0.3 (ADE 1.95), cand1 s = 0.4 (ADE 2.6) -> min-ADE picks cand0
// min-ADE: S = (0.1 + 0.3) / 2 = 0.2; single: S = (0.2 + 0.3) / 2 = 0.25.

TEST_F(ReportTest, MetricsJsonHasTheDesignKeysAndHandValues) {
  ASSERT_TRUE(testing::WriteTestPredictions(dir_ + "/ramp.arrow", {{"a", {Ramp(0.2), Ramp(0.1)}},
                                                                    {"b", {Ramp(0.3), Ramp(0.4)}},
                                                                    {"c", {Ramp(0), Ramp(0)}}})
                  .ok());
  EvalOptions o = Options();
  o.predictions_paths = {dir_ + "/ramp.arrow"};
  ASSERT_TRUE(RunEval(o).ok());
  const json m = ReadJson(dir_ + "/report/metrics.json");
  ASSERT_TRUE(m.contains("ramp"));
  ASSERT_TRUE(m.contains("ramp.single"));
  ASSERT_TRUE(m.contains("cv"));
  ASSERT_TRUE(m.contains("ca_yr"));
  const json& mm = m["ramp"];
  EXPECT_EQ(mm["selection"], "min_ade_of_2");
  EXPECT_EQ(mm["n"], 2);
  EXPECT_NEAR(mm["at_time"]["l2_1s"].get<double>(), 0.4, 1e-9);
  EXPECT_NEAR(mm["at_time"]["l2_2s"].get<double>(), 0.8, 1e-9);
  EXPECT_NEAR(mm["at_time"]["l2_3s"].get<double>(), 1.2, 1e-9);
  EXPECT_NEAR(mm["at_time"]["l2_6s"].get<double>(), 2.4, 1e-9);
  EXPECT_NEAR(mm["averaged"]["l2_1s"].get<double>(), 0.3, 1e-9);
  EXPECT_NEAR(mm["averaged"]["l2_2s"].get<double>(), 0.5, 1e-9);
  EXPECT_NEAR(mm["averaged"]["l2_3s"].get<double>(), 0.7, 1e-9);
  EXPECT_FALSE(mm["averaged"].contains("l2_6s"));
  EXPECT_NEAR(mm["ade"].get<double>(), 1.3, 1e-9);
  EXPECT_NEAR(mm["fde"].get<double>(), 2.4, 1e-9);
  EXPECT_NEAR(mm["failure_rate"].get<double>(), 0.5, 1e-12);  // b's FDE 3.6 m > 2 m, a's 1.2 m is not
  const json& single = m["ramp.single"];
  EXPECT_EQ(single["selection"], "single");
  EXPECT_NEAR(single["at_time"]["l2_1s"].get<double>(), 0.5, 1e-9);
  EXPECT_NEAR(single["at_time"]["l2_2s"].get<double>(), 1.0, 1e-9);
  EXPECT_NEAR(single["at_time"]["l2_3s"].get<double>(), 1.5, 1e-9);
  EXPECT_NEAR(single["at_time"]["l2_6s"].get<double>(), 3.0, 1e-9);
  EXPECT_NEAR(single["averaged"]["l2_1s"].get<double>(), 0.375, 1e-9);
  EXPECT_NEAR(single["averaged"]["l2_2s"].get<double>(), 0.625, 1e-9);
  EXPECT_NEAR(single["averaged"]["l2_3s"].get<double>(), 0.875, 1e-9);
  EXPECT_NEAR(single["ade"].get<double>(), 1.625, 1e-9);
  EXPECT_NEAR(single["fde"].get<double>(), 3.0, 1e-9);
  EXPECT_NEAR(single["failure_rate"].get<double>(), 1.0, 1e-12);  // FDE 2.4 and 3.6 m
  // cv is exact on a straight 2 m/s ground truth.
  EXPECT_EQ(m["cv"]["selection"], "single");
  EXPECT_NEAR(m["cv"]["at_time"]["l2_6s"].get<double>(), 0.0, 1e-9);
  EXPECT_EQ(m["cv"]["n"], 2);
  for (const auto& [name, v] : m.items()) {
    std::vector<std::string> keys;
    for (const auto& [k, unused] : v.items()) keys.push_back(k);
    std::sort(keys.begin(), keys.end());  // nlohmann::json keeps keys sorted; the file keeps our order
    EXPECT_EQ(keys, (std::vector<std::string>{"ade", "at_time", "averaged", "collision", "comfort_rate", "failure_rate",
                                              "fde", "n", "progress", "selection"}))
        << name;
  }
  // The collision rate in both conventions, as report.json has it (the agent sits on ramp's path).
  const json r = ReadJson(dir_ + "/report/report.json");
  for (const char* name : {"ramp", "cv"}) {
    for (const char* convention : {"at_time", "averaged"}) {
      EXPECT_EQ(m[name]["collision"][convention], r["models"][name]["collision"][convention]) << name << convention;
    }
  }
  // The file keeps the DESIGN.md order.
  auto text = ReadFileToString(dir_ + "/report/metrics.json");
  ASSERT_TRUE(text.ok());
  const nlohmann::ordered_json file = nlohmann::ordered_json::parse(*text);
  std::vector<std::string> order;
  for (const auto& [k, unused] : file["ramp"].items()) order.push_back(k);
  EXPECT_EQ(order, (std::vector<std::string>{"selection", "at_time", "averaged", "ade", "fde", "failure_rate",
                                             "comfort_rate", "progress", "n", "collision"}));
}

TEST_F(ReportTest, ReportJsonLabelsExclusionsCollisionsAndBreakdowns) {
  ASSERT_TRUE(RunEval(Options()).ok());
  const json r = ReadJson(dir_ + "/report/report.json");
  const json& bad = r["inputs"]["predictions"]["model"]["bad_input"];
  EXPECT_EQ(bad["rows_total"], 3);
  EXPECT_EQ(bad["rows_scored"], 2);
  EXPECT_EQ(bad["excluded_by_reason"]["token_not_in_clips"], 1);
  const json& model = r["models"]["model"];
  EXPECT_EQ(model["selection"], "min_ade_of_2");
  EXPECT_NE(model["overall"]["at_time.l2_1s"]["label"].get<std::string>().find("at-time"), std::string::npos);
  EXPECT_EQ(model["overall"]["ade"]["ci95"].size(), 2u);
  // Collisions. Ego box 4.084 x 1.85. Clip b: agent at frame 6 on waypoint 5 (6, 0) -> the ground
  // truth collides at step 5: masked for every entry. Agent at frame 2 at (2, 2), 1.8 wide:
  // spans y in [1.1, 2.9]; the ego box at waypoint 1 spans y in [dy - 0.925, dy + 0.925]:
  //   model (b picks dy = 2): hits at step 1; cv (dy = 0): misses; model.single (dy = 2): hits.
  const json& col = model["collision"];
  EXPECT_EQ(col["gt_collides_masked_clips"]["col_3s"], 1);
  EXPECT_NEAR(col["at_time"]["col_1s"].get<double>(), 0.5, 1e-12);  // b of {a, b}
  EXPECT_NEAR(col["at_time"]["col_3s"].get<double>(), 0.0, 1e-12);  // a only (b masked)
  EXPECT_NEAR(col["averaged"]["col_1s"].get<double>(), 0.25, 1e-12);  // steps 0, 1: (0 + 0.5) / 2
  EXPECT_NEAR(r["models"]["cv"]["collision"]["at_time"]["col_1s"].get<double>(), 0.0, 1e-12);
  // Per command and per scene.
  EXPECT_NEAR(model["per_command"]["Keep_Straight"]["ade"]["value"].get<double>(), 0.5, 1e-9);
  EXPECT_NEAR(model["per_command"]["Slight_Left"]["ade"]["value"].get<double>(), 2.0, 1e-9);
  EXPECT_EQ(model["per_scene"]["scene-B"]["n"], 1);
  // Paired: model vs cv on 2 common clips: ADE 1.25 vs 0.
  bool found = false;
  for (const json& p : r["paired_comparisons"]) {
    if (p["a"]["name"] == "model" && p["b"]["name"] == "cv") {
      found = true;
      EXPECT_EQ(p["ade"]["n_common_clips"], 2);
      EXPECT_NEAR(p["ade"]["mean_diff_a_minus_b"].get<double>(), 1.25, 1e-9);
    }
  }
  EXPECT_TRUE(found);
  // Markdown in the paper's layout.
  auto md = ReadFileToString(dir_ + "/report/report.md");
  ASSERT_TRUE(md.ok());
  EXPECT_NE(md->find("| Method | Selection | L2 (m) 1s | 2s | 3s | Avg. |"), std::string::npos);
  EXPECT_NE(md->find("| model | min_ade_of_2 | 1.250 | 1.250 | 1.250 | 1.250 |"), std::string::npos);
  EXPECT_NE(md->find("token_not_in_clips: 1"), std::string::npos);
  // Per-clip shard: the declared metrics kind, one row per (entry, clip).
  auto reader = shard::ShardReader::Open(dir_ + "/report/per_clip.arrow");
  ASSERT_TRUE(reader.ok());
  EXPECT_TRUE(shard::CheckDeclared((*reader)->schema(), dir_ + "/report/per_clip.arrow", "metrics").ok());
  EXPECT_EQ((*reader)->num_rows(), 4 * 2);
}

// Keyframe timing, by hand. Clip j is a car at 10 m/s whose keyframes all come 0.05 s late: its
// keyframe truth at t is 10 (t + 0.05), so constant velocity (10 t) misses every waypoint by
// 0.5 m, and against the truth re-timed to the nominal times by nothing. Clip n has the nominal
// times (both errors 0). Clip u repeats a time: scored as usual, left out of the diagnostic.
TEST_F(ReportTest, NominalTimeDiagnosticByHand) {
  TestClip j, n, u;
  j.token = "j";
  j.speed = 10;
  for (int i = 0; i < 12; ++i) {
    j.future_time_s[i] = 0.5 * (i + 1) + 0.05;
    j.gt[2 * i] = 10 * j.future_time_s[i];
  }
  n.token = "n";
  n.speed = 10;
  n.gt = Straight(10);
  u = n;
  u.token = "u";
  u.future_time_s[3] = u.future_time_s[2];
  ASSERT_TRUE(testing::WriteTestClips(dir_ + "/timed.arrow", {j, n, u}, false, false, true).ok());
  EvalOptions o;
  o.clips_path = dir_ + "/timed.arrow";
  o.baselines = {Baseline::kConstantVelocity};
  o.out_dir = dir_ + "/timed";
  o.bootstrap_resamples = 100;
  o.figures = false;
  ASSERT_TRUE(RunEval(o).ok());
  const json m = ReadJson(o.out_dir + "/metrics.json");
  EXPECT_EQ(m["cv"]["n"], 3);
  EXPECT_NEAR(m["cv"]["at_time"]["l2_1s"].get<double>(), 0.5 / 3, 1e-6);  // the headline: keyframe truth (6 decimals)
  const json r = ReadJson(o.out_dir + "/report.json");
  const json& timing = r["keyframe_timing"];
  EXPECT_EQ(timing["clips"], 2);
  EXPECT_EQ(timing["clips_unusable"], 1);
  EXPECT_NEAR(timing["mean_abs_offset_s"]["1s"].get<double>(), 0.025, 1e-9);
  EXPECT_NEAR(timing["max_abs_offset_s"]["3s"].get<double>(), 0.05, 1e-9);
  const json& nominal = r["models"]["cv"]["nominal_time_truth"];
  EXPECT_EQ(nominal["n"], 2);
  for (const char* k : {"at_time.l2_1s", "at_time.l2_2s", "at_time.l2_3s", "at_time.l2_6s", "ade"}) {
    EXPECT_NEAR(nominal[k]["value"].get<double>(), 0.0, 1e-9) << k;
  }
  EXPECT_NEAR(r["models"]["cv"]["overall"]["ade"]["value"].get<double>(), 0.5 / 3, 1e-6);
  auto md = ReadFileToString(o.out_dir + "/report.md");
  ASSERT_TRUE(md.ok());
  EXPECT_NE(md->find("## L2 at time t against the truth at the nominal times (diagnostic)"), std::string::npos);
  EXPECT_NE(md->find("0.025 s at 1 s"), std::string::npos);

  // Clips without the column: said so, and null per model.
  ASSERT_TRUE(RunEval(Options()).ok());
  const json plain = ReadJson(dir_ + "/report/report.json");
  ASSERT_TRUE(plain["keyframe_timing"].is_string());
  EXPECT_EQ(plain["keyframe_timing"].get<std::string>().rfind("not computed", 0), 0u);
  EXPECT_TRUE(plain["models"]["model"]["nominal_time_truth"].is_null());
}

TEST_F(ReportTest, BaselinesOnlyAndFdeRule) {
  EvalOptions o = Options();
  o.predictions_paths.clear();
  o.baselines = {Baseline::kConstantVelocity};
  EvalResult res;
  ASSERT_TRUE(RunEval(o, &res).ok());
  ASSERT_EQ(res.entries.size(), 1u);
  EXPECT_EQ(res.entries[0].name, "cv");
  o = Options();
  o.min_by = Selection::kMinFde;
  ASSERT_TRUE(RunEval(o, &res).ok());
  EXPECT_EQ(res.entries[0].selection, "min_fde_of_2");
}

TEST_F(ReportTest, UsageErrors) {
  EvalOptions o = Options();
  o.predictions_paths.clear();
  o.baselines.clear();
  EXPECT_EQ(RunEval(o).code(), StatusCode::kInvalidArgument);
  EXPECT_NE(o.Check().message().find("nothing to score"), std::string::npos);
  o = Options();
  o.min_by = Selection::kSingle;  // not a min-of-K rule
  EXPECT_EQ(RunEval(o).code(), StatusCode::kInvalidArgument);
  EXPECT_NE(o.Check().message().find("--min-by"), std::string::npos);
  // The names become enums at the command line: unknown ones are refused there.
  EXPECT_EQ(ParseBaselines({"cv", "magic"}).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(ParseMinRule("median").status().code(), StatusCode::kInvalidArgument);
  auto none = ParseBaselines({"none"});
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
  o = Options();
  o.clips_path = dir_ + "/missing.arrow";
  EXPECT_FALSE(RunEval(o).ok());
}

// A predictions shard of which no row scores is an error naming the file, the reasons and the
// first rows (exit 1), and no report is written.
TEST_F(ReportTest, AShardOfWhichNothingScoresIsAnError) {
  EvalOptions o = Options();
  std::vector<TestPrediction> rows = {{"zzz", {std::vector<double>(24, 0.0)}}, {"yyy", {std::vector<double>(24, 0.0)}}};
  ASSERT_TRUE(testing::WriteTestPredictions(dir_ + "/empty.arrow", rows).ok());
  o.predictions_paths = {dir_ + "/empty.arrow"};
  o.out_dir = dir_ + "/nothing";
  const Status st = RunEval(o);
  EXPECT_EQ(st.code(), StatusCode::kInvalidData);
  EXPECT_NE(st.message().find(dir_ + "/empty.arrow: none of its 2 rows could be scored (2 token_not_in_clips)\n  "
                              "zzz: token_not_in_clips"),
            std::string::npos)
      << st.message();
  EXPECT_FALSE(std::filesystem::exists(o.out_dir));
}

// An entry that scores no clip (here cv, every clip's ego state NaN) has null figures, not NaN.
TEST_F(ReportTest, NoScoredClipGivesNullNotNaN) {
  TestClip a;
  a.token = "a";
  a.gt = Straight(2.0);
  a.speed = std::nan("");
  ASSERT_TRUE(testing::WriteTestClips(dir_ + "/nan_speed.arrow", {a}).ok());
  EvalOptions o = Options();
  o.clips_path = dir_ + "/nan_speed.arrow";
  o.predictions_paths.clear();
  o.names.clear();
  o.commands_path.clear();
  o.baselines = {Baseline::kConstantVelocity};
  ASSERT_TRUE(RunEval(o).ok());
  const json m = ReadJson(dir_ + "/report/metrics.json");
  EXPECT_EQ(m["cv"]["n"], 0);
  EXPECT_TRUE(m["cv"]["ade"].is_null());
  EXPECT_TRUE(m["cv"]["at_time"]["l2_1s"].is_null());
  auto text = ReadFileToString(dir_ + "/report/metrics.json");
  EXPECT_EQ(text->find("NaN"), std::string::npos);
}

TEST_F(ReportTest, CommandLineTool) {
  const char* bin = std::getenv("NAVIDRIVE_BIN");
  const std::string tool = std::string(bin ? bin : NAVIDRIVE_BINARY_DIR "/bin") + "/eval-l2";
  if (!std::filesystem::exists(tool)) GTEST_SKIP() << tool << " is not built";
  const std::string out = dir_ + "/cli-report";
  const std::string cmd = tool + " -q --clips " + dir_ + "/clips.arrow --predictions " + dir_ +
                          "/model.arrow --baseline cv --bootstrap 50 --no-figures --out " + out + " 2> " + dir_ +
                          "/stderr.txt";
  EXPECT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_TRUE(std::filesystem::exists(out + "/metrics.json"));
  // The sanity warning reaches stderr even under -q.
  auto err = ReadFileToString(dir_ + "/stderr.txt");
  ASSERT_TRUE(err.ok());
  EXPECT_NE(err->find("`model` (min_ade_of_2) is worse than constant velocity"), std::string::npos) << *err;
  // Usage errors: exit code 2.
  const int rc = std::system((tool + " -q --predictions x.arrow 2>/dev/null").c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 2);
  const std::string base = tool + " -q --clips " + dir_ + "/clips.arrow --no-figures --out " + out;
  EXPECT_EQ(WEXITSTATUS(std::system((base + " --baseline magic 2>/dev/null").c_str())), 2);
  EXPECT_EQ(WEXITSTATUS(std::system((base + " --baseline cv --min-by median 2>/dev/null").c_str())), 2);
  EXPECT_EQ(WEXITSTATUS(std::system((base + " --baseline none 2>/dev/null").c_str())), 2);
}

// The headline entries (the ones paired) are found by their selection rule, not their name: a
// shard named "a.single" is still a min-of-K entry, and its ".single" companion still is not.
TEST_F(ReportTest, PairsHeadlineEntriesBySelectionNotByName) {
  EvalOptions o = Options();
  o.predictions_paths = {dir_ + "/model.arrow", dir_ + "/model.arrow"};
  o.names = {"a.single", "b"};
  EvalResult res;
  ASSERT_TRUE(RunEval(o, &res).ok());
  std::vector<std::string> names;
  for (const EntrySummary& e : res.entries) names.push_back(e.name);
  EXPECT_EQ(names, (std::vector<std::string>{"a.single", "a.single.single", "b", "b.single", "cv", "ca_yr"}));
  EXPECT_EQ(res.entries[0].rule, Selection::kMinAde);
  EXPECT_EQ(res.entries[0].selection, "min_ade_of_2");
  EXPECT_EQ(res.entries[1].rule, Selection::kSingle);
  EXPECT_TRUE(res.entries[4].is_baseline);
  const json r = ReadJson(dir_ + "/report/report.json");
  std::vector<std::pair<std::string, std::string>> pairs;
  for (const json& p : r["paired_comparisons"]) pairs.emplace_back(p["a"]["name"], p["b"]["name"]);
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"a.single", "b"}, {"a.single", "cv"}, {"a.single", "ca_yr"}, {"b", "cv"}, {"b", "ca_yr"}, {"cv", "ca_yr"}};
  EXPECT_EQ(pairs, expected);
  // The same shard twice: a.single and b agree on every clip.
  EXPECT_EQ(r["paired_comparisons"][0]["ade"]["n_common_clips"], 2);
  EXPECT_NEAR(r["paired_comparisons"][0]["ade"]["mean_diff_a_minus_b"].get<double>(), 0.0, 1e-12);
  // The per-command table has one column per headline entry.
  auto md = ReadFileToString(dir_ + "/report/report.md");
  ASSERT_TRUE(md.ok());
  EXPECT_NE(md->find("| Command | a.single | b | cv | ca_yr |"), std::string::npos);
}

// (title, header cells) of every table: "## " headings and "| a | b |" rows of report.md.
std::vector<std::pair<std::string, std::vector<std::string>>> MarkdownTables(const std::string& md) {
  std::vector<std::pair<std::string, std::vector<std::string>>> tables;
  std::istringstream in(md);
  std::string line, title;
  bool in_table = false;
  while (std::getline(in, line)) {
    if (line.rfind("## ", 0) == 0) title = line.substr(3);
    const bool row = line.rfind("| ", 0) == 0;
    if (row && !in_table) {
      std::vector<std::string> cells;
      for (size_t at = 2; at < line.size();) {
        const size_t end = line.find(" |", at);
        cells.push_back(line.substr(at, end - at));
        at = end + 3;
      }
      tables.emplace_back(title, cells);
    }
    in_table = row || line.rfind("|---", 0) == 0;
  }
  return tables;
}

std::string HtmlUnescape(std::string s) {
  for (const auto& [entity, c] : std::vector<std::pair<std::string, std::string>>{
           {"&lt;", "<"}, {"&gt;", ">"}, {"&quot;", "\""}, {"&amp;", "&"}}) {
    for (size_t at = s.find(entity); at != std::string::npos; at = s.find(entity, at + 1)) s.replace(at, entity.size(), c);
  }
  return s;
}

// The same from index.html: each <table>'s <th> cells and the <h2> before it, unescaped.
std::vector<std::pair<std::string, std::vector<std::string>>> HtmlTables(const std::string& html) {
  std::vector<std::pair<std::string, std::vector<std::string>>> tables;
  std::string title;
  for (size_t at = 0; at < html.size();) {
    const size_t h2 = html.find("<h2>", at), table = html.find("<table>", at);
    if (h2 == std::string::npos && table == std::string::npos) break;
    if (h2 < table) {
      const size_t end = html.find("</h2>", h2);
      title = HtmlUnescape(html.substr(h2 + 4, end - h2 - 4));
      at = end;
      continue;
    }
    const size_t row_end = html.find("</tr>", table);
    std::vector<std::string> cells;
    for (size_t th = html.find("<th>", table); th < row_end; th = html.find("<th>", th + 1)) {
      cells.push_back(HtmlUnescape(html.substr(th + 4, html.find("</th>", th) - th - 4)));
    }
    tables.emplace_back(title, cells);
    at = row_end;
  }
  return tables;
}

// report.md and index.html render one table model: the same tables, titles and columns, the
// nominal-time, per-command and collision-average columns included.
TEST_F(ReportTest, MarkdownAndHtmlShowTheSameTables) {
  TestClip a, b;
  a.token = "a";
  a.gt = Straight(2.0);
  a.speed = 2.0;
  b = a;
  b.token = "b";
  b.scene = "scene-B";
  ASSERT_TRUE(testing::WriteTestClips(dir_ + "/timed.arrow", {a, b}, true, false, true).ok());
  EvalOptions o = Options();
  o.clips_path = dir_ + "/timed.arrow";
  o.figures = false;
  ASSERT_TRUE(RunEval(o).ok());
  auto md = ReadFileToString(dir_ + "/report/report.md");
  auto html = ReadFileToString(dir_ + "/report/index.html");
  ASSERT_TRUE(md.ok() && html.ok());
  const auto md_tables = MarkdownTables(*md);
  const auto html_tables = HtmlTables(*html);
  std::vector<std::string> titles;
  for (const auto& [title, unused] : md_tables) titles.push_back(title);
  EXPECT_EQ(titles, (std::vector<std::string>{
                        "L2 at time t (UniAD / NaviDriveVLM convention)",
                        "L2 averaged up to t (ST-P3 / VAD convention)",
                        "L2 at time t against the truth at the nominal times (diagnostic)",
                        "Long horizon",
                        "Comfort and progress (NAVSIM-style)",
                        "Collision rate (%)",
                        "Bad input (excluded explicitly, never averaged in)",
                        "Per command (at-time Avg. L2 of 1/2/3 s, m; n in parentheses)",
                        "Paired comparisons (common tokens; a − b; paired bootstrap, two-sided p)",
                        "Paired comparisons of single trajectories (common tokens; a − b; paired bootstrap, "
                        "two-sided p)",
                    }));
  EXPECT_EQ(md_tables, html_tables);
  ASSERT_EQ(md_tables.size(), 10u);
  EXPECT_EQ(md_tables[5].second.size(), 10u);  // collision: at-time and averaged 1/2/3 s with their Avg.
  EXPECT_EQ(md_tables[8].second.size(), 9u);   // paired: at-time Avg. and ADE
  EXPECT_EQ(md_tables[8].second.size(), 9u);   // paired single trajectories: averaged Avg. and at-time Avg.
  EXPECT_NE(html->find("<td>Keep_Straight</td><td>0.500 (1)</td>"), std::string::npos);
}

// The sanity verdict by hand. Fixture: cv is exact (0 m), model min-ADE picks dy = 0.5 (a) and
// 2 (b): at-time Avg. 1.25 m; model.single dy = 1 and 2: 1.5 m. Both lose to cv.
TEST_F(ReportTest, SanityWarnsWhereAModelLosesToConstantVelocity) {
  EvalOptions o = Options();
  o.figures = true;  // the figures are drawn all the same
  ASSERT_TRUE(RunEval(o).ok());
  const json r = ReadJson(dir_ + "/report/report.json");
  const json& sanity = r["sanity"];
  EXPECT_EQ(sanity["reference"], "cv");
  ASSERT_EQ(sanity["entries"].size(), 2u);  // the model entries only
  const json& m = sanity["entries"]["model"];
  EXPECT_EQ(m["selection"], "min_ade_of_2");
  EXPECT_EQ(m["verdict"], "worse_than_cv");
  EXPECT_NEAR(m["at_time_avg_m"].get<double>(), 1.25, 1e-9);
  EXPECT_NEAR(m["cv_at_time_avg_m"].get<double>(), 0.0, 1e-9);
  EXPECT_EQ(sanity["entries"]["model.single"]["verdict"], "worse_than_cv");
  EXPECT_NEAR(sanity["entries"]["model.single"]["at_time_avg_m"].get<double>(), 1.5, 1e-9);
  auto md = ReadFileToString(dir_ + "/report/report.md");
  auto html = ReadFileToString(dir_ + "/report/index.html");
  ASSERT_TRUE(md.ok() && html.ok());
  const std::string line =
      "**Warning:** `model` (min_ade_of_2) is worse than constant velocity on the headline at-time Avg. L2 (mean of "
      "1/2/3 s): 1.250 m against 0.000 m for `cv`.\n";
  const size_t at = md->find(line);
  ASSERT_NE(at, std::string::npos) << *md;
  EXPECT_LT(at, md->find("## L2 at time t"));  // before the tables
  EXPECT_NE(md->find("`model.single` (single) is worse than constant velocity on the headline at-time Avg. L2 (mean "
                     "of 1/2/3 s): 1.500 m against 0.000 m"),
            std::string::npos);
  EXPECT_NE(html->find("<p class=\"warning\"><strong>Warning:</strong> <code>model</code> (min_ade_of_2) is worse "
                       "than constant velocity"),
            std::string::npos);
  EXPECT_NE(html->find("l2_vs_horizon.png"), std::string::npos);  // figures never hidden
  EXPECT_TRUE(std::filesystem::exists(dir_ + "/report/l2_vs_horizon.png"));
}

// A model that beats cv gets no warning; one that loses does. Clip a: truth straight at 2 m/s,
// ego speed 1 m/s, so cv misses by t m at t: Avg. (1 + 2 + 3) / 3 = 2 m. good = Ramp(0.2):
// 0.4 t, Avg. 0.8 m; bad = Ramp(1): 2 t, Avg. 4 m.
TEST_F(ReportTest, SanityVerdictByHand) {
  TestClip a;
  a.token = "a";
  a.gt = Straight(2.0);
  a.speed = 1.0;
  ASSERT_TRUE(testing::WriteTestClips(dir_ + "/slow.arrow", {a}).ok());
  ASSERT_TRUE(testing::WriteTestPredictions(dir_ + "/good.arrow", {{"a", {Ramp(0.2)}}}).ok());
  ASSERT_TRUE(testing::WriteTestPredictions(dir_ + "/bad.arrow", {{"a", {Ramp(1.0)}}}).ok());
  EvalOptions o = Options();
  o.clips_path = dir_ + "/slow.arrow";
  o.predictions_paths = {dir_ + "/good.arrow", dir_ + "/bad.arrow"};
  o.commands_path.clear();
  ASSERT_TRUE(RunEval(o).ok());
  const json s = ReadJson(dir_ + "/report/report.json")["sanity"]["entries"];
  EXPECT_EQ(s["good"]["verdict"], "ok");
  EXPECT_NEAR(s["good"]["at_time_avg_m"].get<double>(), 0.8, 1e-9);
  EXPECT_NEAR(s["good"]["cv_at_time_avg_m"].get<double>(), 2.0, 1e-9);
  EXPECT_FALSE(s["good"].contains("reason"));
  EXPECT_EQ(s["bad"]["verdict"], "worse_than_cv");
  EXPECT_NEAR(s["bad"]["at_time_avg_m"].get<double>(), 4.0, 1e-9);
  auto md = ReadFileToString(dir_ + "/report/report.md");
  ASSERT_TRUE(md.ok());
  EXPECT_EQ(md->find("`good`"), std::string::npos);
  EXPECT_NE(md->find("**Warning:** `bad` (single) is worse than constant velocity on the headline at-time Avg. L2 "
                     "(mean of 1/2/3 s): 4.000 m against 2.000 m for `cv`."),
            std::string::npos);

  // Without cv the check cannot be made, and report.json says so.
  o.baselines = {Baseline::kConstantAccelYawRate};
  ASSERT_TRUE(RunEval(o).ok());
  const json none = ReadJson(dir_ + "/report/report.json")["sanity"];
  EXPECT_TRUE(none["reference"].is_null());
  EXPECT_EQ(none["entries"]["bad"]["verdict"], "not_checked");
  EXPECT_NE(none["entries"]["bad"]["reason"].get<std::string>().find("cv is not among the baselines"),
            std::string::npos);
  EXPECT_NEAR(none["entries"]["bad"]["at_time_avg_m"].get<double>(), 4.0, 1e-9);
  EXPECT_TRUE(none["entries"]["bad"]["cv_at_time_avg_m"].is_null());
  md = ReadFileToString(dir_ + "/report/report.md");
  EXPECT_EQ(md->find("Warning"), std::string::npos);
}

// The terminal summary, by hand: model (min-ADE dy 0.5 and 2: 1.25 m at every horizon, both
// conventions), model.single (dy 1 and 2: 1.5 m), cv and ca_yr exact; both model entries lose to cv.
// Every trajectory is comfortable (a lateral offset of up to 2 m from the origin: at most 2.1 m/s^2
// lateral, by tests/eval/comfort_reference.py) and ends level with the truth's end (progress 1).
TEST_F(ReportTest, SummaryIsAShortTableWithTheVerdictAndThePage) {
  EvalOptions o = Options();
  o.summary = true;
  EvalResult res;
  ASSERT_TRUE(RunEval(o, &res).ok());
  const std::string expected =
      "eval-l2: 2 clips of " + o.clips_path + "; L2 (m), at time t and averaged up to t\n"
      "Method        Selection     at-time 1s     2s     3s   Avg.  averaged 1s     2s     3s   Avg.  Comfortable  "
      "Progress  n\n"
      "model         min_ade_of_2       1.250  1.250  1.250  1.250        1.250  1.250  1.250  1.250      100.0 %     "
      "1.000  2\n"
      "model.single  single             1.500  1.500  1.500  1.500        1.500  1.500  1.500  1.500      100.0 %     "
      "1.000  2\n"
      "cv            single             0.000  0.000  0.000  0.000        0.000  0.000  0.000  0.000      100.0 %     "
      "1.000  2\n"
      "ca_yr         single             0.000  0.000  0.000  0.000        0.000  0.000  0.000  0.000      100.0 %     "
      "1.000  2\n"
      "Warning: `model` (min_ade_of_2) is worse than constant velocity on the headline at-time Avg. L2 (mean of "
      "1/2/3 s): 1.250 m against 0.000 m for `cv`.\n"
      "Warning: `model.single` (single) is worse than constant velocity on the headline at-time Avg. L2 (mean of "
      "1/2/3 s): 1.500 m against 0.000 m for `cv`.\n"
      "Report: " + o.out_dir + "/index.html\n";
  EXPECT_EQ(res.summary, expected);
  EXPECT_TRUE(std::filesystem::exists(o.out_dir + "/index.html"));
  // Without cv the verdict says it was not checked; without --summary there is none.
  o.baselines = {Baseline::kConstantAccelYawRate};
  ASSERT_TRUE(RunEval(o, &res).ok());
  EXPECT_NE(res.summary.find("Sanity: not checked (cv is not among the baselines (--baseline)).\n"), std::string::npos)
      << res.summary;
  o.summary = false;
  ASSERT_TRUE(RunEval(o, &res).ok());
  EXPECT_TRUE(res.summary.empty());
}

TEST(ReportTableTest, RendersPlainTextAligned) {
  Section s;
  s.title = "T";
  s.table = Table{{"Method", "Selection", "Avg."}, {{"a", "single", "1.000"}, {"long—name", "min", "—"}}};
  EXPECT_EQ(RenderText(s),
            "T\n"
            "Method     Selection   Avg.\n"
            "a          single     1.000\n"
            "long—name  min            —\n");
}

TEST(ReportTableTest, RendersOneSectionAsMarkdownAndHtml) {
  Section s;
  s.title = "T";
  s.intro = "Intro with `code` & more.";
  s.table = Table{{"Method", "n"}, {{"<a>", "1"}, {"b", "2"}}};
  s.outro = "Outro.";
  EXPECT_EQ(RenderMarkdown(s),
            "## T\n\nIntro with `code` & more.\n\n| Method | n |\n|---|---|\n| <a> | 1 |\n| b | 2 |\n\nOutro.\n\n");
  EXPECT_EQ(RenderHtml(s),
            "<h2>T</h2>\n<p class=\"note\">Intro with <code>code</code> &amp; more.</p>\n"
            "<table><tr><th>Method</th><th>n</th></tr>\n<tr><td>&lt;a&gt;</td><td>1</td></tr>\n"
            "<tr><td>b</td><td>2</td></tr>\n</table>\n<p class=\"note\">Outro.</p>\n");
  const Section paragraph{"", "Only `this`.", std::nullopt, ""};
  EXPECT_EQ(RenderMarkdown(paragraph), "Only `this`.\n\n");
  EXPECT_EQ(RenderHtml(paragraph), "<p class=\"note\">Only <code>this</code>.</p>\n");
}

}  // namespace
}  // namespace navidrive::eval
