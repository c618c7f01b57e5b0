#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "action/action_fit.h"
#include "action/kinematics.h"
#include "shard/declared.h"
#include "shard/reader.h"
#include "shard/writer.h"
#include "util/hash.h"

namespace navidrive::action {
namespace {

using namespace navidrive::shard;

std::string TempPath(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("navidrive_action_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

struct ClipRow {
  std::string token;
  std::vector<double> wp_future;  // 36
  double speed_mps;
  double accel_mps2;
  std::vector<double> wp_past = std::vector<double>(12, 0.0);  // 4 × (x, y, yaw), oldest first
};

// The past that `control` held for 2 s before reaching the origin at speed v0: integrated
// backward, so the consistent past fit's answer is known.
std::vector<double> PastOf(const Control& control, double v0) {
  const std::vector<Control> controls(4, control);
  const std::vector<State> back = IntegrateBackward(controls, v0);
  std::vector<double> wp;
  for (int k = 0; k < 4; ++k) wp.insert(wp.end(), {back[3 - k].x_m, back[3 - k].y_m, back[3 - k].heading_rad});
  return wp;
}

// Waypoints driven by `controls` from speed v0, so the consistent fit's answer is known.
std::vector<double> WaypointsOf(const std::vector<Control>& controls, double v0) {
  std::vector<double> wp;
  for (const State& s : Integrate({0, 0, 0, v0}, controls, kDtS)) wp.insert(wp.end(), {s.x_m, s.y_m, s.heading_rad});
  return wp;
}

Status WriteClips(const std::string& path, const std::vector<ClipRow>& rows) {
  NAVI_ASSIGN_OR_RETURN(const DeclaredSchema* declared, FindDeclaredSchema("clips"));
  Schema schema = declared->ToSchema();
  declared->BaseMetadata("action_test").StampOnto(&schema);
  NAVI_ASSIGN_OR_RETURN(auto w, ShardWriter::Open(path, schema));
  for (size_t i = 0; i < rows.size(); ++i) {
    const ClipRow& r = rows[i];
    NAVI_RETURN_IF_ERROR(w->column<StringBuilder>("token").Append(r.token));
    NAVI_RETURN_IF_ERROR(w->column<StringBuilder>("scene_name").Append("scene-test"));
    w->column<NumericBuilder<int64_t>>("timestamp_us").Append(1'000'000 * static_cast<int64_t>(i));
    w->column<FixedSizeListBuilder>("wp_past").AppendValues(r.wp_past.data());
    w->column<FixedSizeListBuilder>("wp_future").AppendValues(r.wp_future.data());
    w->column<NumericBuilder<double>>("speed_mps").Append(r.speed_mps);
    const double accel[2] = {r.accel_mps2, 0.0};
    w->column<FixedSizeListBuilder>("accel_mps2").AppendValues(accel);
    w->column<NumericBuilder<double>>("yaw_rate_rps").Append(0.0);
    NAVI_RETURN_IF_ERROR(w->column<StringBuilder>("ego_state_source").Append("synthetic"));
    NAVI_RETURN_IF_ERROR(w->EndRows());
  }
  return w->Finish();
}

struct ActionRow {
  std::string token;
  std::vector<Control> actions;
  std::string status;
  std::string detail;
  bool has_ade = false;
  double ade_m = 0;
  std::vector<Control> past;
  std::string past_status;
  bool has_past_ade = false;
  double past_ade_m = 0;
};

std::vector<ActionRow> ReadActions(const ShardReader& reader) {
  std::vector<ActionRow> out;
  for (int b = 0; b < reader.num_batches(); ++b) {
    const RecordBatch batch = reader.ReadBatch(b).value();
    const Schema& s = reader.schema();
    auto col = [&](const char* name) -> const ArrayData& { return batch.column(s.FieldIndex(name)); };
    const auto token = AsString(col("token")).value();
    const auto list = AsList(col("actions_future")).value();
    const auto pairs = AsFlatFixedSizeList<double>(*list.child, 2).value();
    const auto status = AsString(col(kColFitStatus)).value();
    const auto detail = AsString(col(kColFitDetail)).value();
    const auto ade = AsNumeric<double>(col(kColFitAde)).value();
    const auto past_list = AsList(col(kColActionsPast)).value();
    const auto past_pairs = AsFlatFixedSizeList<double>(*past_list.child, 2).value();
    const auto past_status = AsString(col(kColPastFitStatus)).value();
    const auto past_ade = AsNumeric<double>(col(kColPastFitAde)).value();
    for (int64_t i = 0; i < batch.num_rows; ++i) {
      ActionRow r;
      r.token = token[i];
      for (int64_t k = list.begin(i); k < list.end(i); ++k) r.actions.push_back({pairs[2 * k], pairs[2 * k + 1]});
      r.status = status[i];
      r.detail = detail[i];
      r.has_ade = ade.IsValid(i);
      r.ade_m = ade[i];
      for (int64_t k = past_list.begin(i); k < past_list.end(i); ++k) {
        r.past.push_back({past_pairs[2 * k], past_pairs[2 * k + 1]});
      }
      r.past_status = past_status[i];
      r.has_past_ade = past_ade.IsValid(i);
      r.past_ade_m = past_ade[i];
      out.push_back(r);
    }
  }
  return out;
}

class ActionFitEndToEnd : public ::testing::Test {
 protected:
  void SetUp() override {
    clips_ = TempPath("clips.arrow");
    rows_.push_back({"straight-brake", WaypointsOf(std::vector<Control>(12, {-1.0, 0.0}), 10.0), 10.0, -1.0,
                     PastOf({-1.0, 0.0}, 10.0)});
    rows_.push_back({"steady-left", WaypointsOf(std::vector<Control>(12, {0.5, 0.04}), 6.0), 6.0, 0.5,
                     PastOf({0.5, 0.04}, 6.0)});
    ClipRow bad{"nan-row", WaypointsOf(std::vector<Control>(12, {0.0, 0.0}), 5.0), 5.0, 0.0};
    bad.wp_future[3 * 6 + 1] = std::nan("");
    rows_.push_back(bad);
    ASSERT_TRUE(WriteClips(clips_, rows_).ok());
  }

  std::string clips_;
  std::vector<ClipRow> rows_;
};

TEST_F(ActionFitEndToEnd, ConsistentModeRecoversTheControlsThatMadeTheWaypoints) {
  ActionFitOptions o;
  o.clips_path = clips_;
  o.out_path = TempPath("actions_consistent.arrow");
  const Status st = RunActionFit(o);
  ASSERT_TRUE(st.ok()) << st.ToString();

  auto reader = ShardReader::Open(o.out_path).value();
  ASSERT_TRUE(CheckDeclared(reader->schema(), o.out_path, "actions").ok());
  const auto rows = ReadActions(*reader);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].token, "straight-brake");
  EXPECT_EQ(rows[1].token, "steady-left");
  const double expected[2][2] = {{-1.0, 0.0}, {0.5, 0.04}};
  for (int r = 0; r < 2; ++r) {
    EXPECT_EQ(rows[r].status, "ok") << rows[r].detail;
    ASSERT_EQ(rows[r].actions.size(), 12u);
    for (const Control& c : rows[r].actions) {
      EXPECT_NEAR(c.accel_mps2, expected[r][0], 1e-3) << rows[r].token;
      EXPECT_NEAR(c.curvature_per_m, expected[r][1], 1e-4) << rows[r].token;
    }
    ASSERT_TRUE(rows[r].has_ade);
    EXPECT_LT(rows[r].ade_m, 1e-3);
    // Past actions: 4 pairs, the same steady controls that led to the current pose.
    EXPECT_EQ(rows[r].past_status, "ok");
    ASSERT_EQ(rows[r].past.size(), 4u);
    for (const Control& c : rows[r].past) {
      EXPECT_NEAR(c.accel_mps2, expected[r][0], 1e-3) << rows[r].token;
      EXPECT_NEAR(c.curvature_per_m, expected[r][1], 1e-4) << rows[r].token;
    }
    ASSERT_TRUE(rows[r].has_past_ade);
    EXPECT_LT(rows[r].past_ade_m, 1e-3);
  }
  // The NaN row's past is finite (if physically odd: at the origin for 2 s, yet at 5 m/s now), so
  // its past actions are fitted even though its future is not — finite values, never NaN.
  EXPECT_NE(rows[2].past_status, "invalid_input");
  ASSERT_EQ(rows[2].past.size(), 4u);
  for (const Control& c : rows[2].past) EXPECT_TRUE(std::isfinite(c.accel_mps2) && std::isfinite(c.curvature_per_m));
  // The NaN row: marked, explained, no actions, no NaN anywhere.
  EXPECT_EQ(rows[2].status, "invalid_input");
  EXPECT_NE(rows[2].detail.find("wp_future[6].y"), std::string::npos) << rows[2].detail;
  EXPECT_TRUE(rows[2].actions.empty());
  EXPECT_FALSE(rows[2].has_ade);

  const ShardMetadata meta = ShardMetadata::FromSchema(reader->schema());
  EXPECT_EQ(meta.producer, "action-fit");
  const auto params = nlohmann::json::parse(meta.params_json);
  EXPECT_EQ(params["mode"], "consistent");
  EXPECT_EQ(params["lambda_jerk"], 0.1);
  EXPECT_EQ(params["lambda_curvature_rate"], 0.1);
  EXPECT_EQ(params["num_past_actions"], 4);
  ASSERT_EQ(meta.input_hashes.size(), 1u);
  EXPECT_EQ(meta.input_hashes[0].first, "clips");
  EXPECT_EQ(meta.input_hashes[0].second, HashFile(clips_).value());
}

TEST_F(ActionFitEndToEnd, PaperModeWritesElevenPairsPerClip) {
  ActionFitOptions o;
  o.clips_path = clips_;
  o.out_path = TempPath("actions_paper.arrow");
  o.mode = FitMode::kPaper;
  ASSERT_TRUE(RunActionFit(o).ok());
  const auto rows = ReadActions(*ShardReader::Open(o.out_path).value());
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].actions.size(), 11u);
  // The first action is pinned to the measured acceleration.
  EXPECT_DOUBLE_EQ(rows[0].actions[0].accel_mps2, -1.0);
  EXPECT_TRUE(rows[2].actions.empty());
  // Past actions as in the released records: 3 pairs, the first pinned to the current acceleration.
  ASSERT_EQ(rows[0].past.size(), 3u);
  EXPECT_DOUBLE_EQ(rows[0].past[0].accel_mps2, -1.0);
  EXPECT_TRUE(rows[0].has_past_ade);
  const ShardMetadata meta = ShardMetadata::FromSchema(ShardReader::Open(o.out_path).value()->schema());
  EXPECT_EQ(nlohmann::json::parse(meta.params_json)["mode"], "paper");
}

TEST_F(ActionFitEndToEnd, StrictModeFailsNamingFileRowAndToken) {
  ActionFitOptions o;
  o.clips_path = clips_;
  o.out_path = TempPath("actions_strict.arrow");
  o.strict = true;
  const Status st = RunActionFit(o);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), StatusCode::kInvalidData);
  EXPECT_NE(st.message().find(clips_), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("row 2"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("nan-row"), std::string::npos) << st.message();
  EXPECT_FALSE(std::filesystem::exists(o.out_path));  // nothing half-written
}

TEST_F(ActionFitEndToEnd, ShardPartWritesOnlyItsRows) {
  ActionFitOptions o;
  o.clips_path = clips_;
  o.out_path = TempPath("actions_part.arrow");
  o.shard = cli::ShardSpec::Parse("1/2").value();  // rows [1, 3)
  ASSERT_TRUE(RunActionFit(o).ok());
  const auto rows = ReadActions(*ShardReader::Open(o.out_path).value());
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].token, "steady-left");
  EXPECT_EQ(rows[1].token, "nan-row");
}

TEST_F(ActionFitEndToEnd, RejectsAShardThatIsNotClips) {
  ActionFitOptions o;
  o.clips_path = clips_;
  o.out_path = TempPath("actions_for_wrong_input.arrow");
  ASSERT_TRUE(RunActionFit(o).ok());
  ActionFitOptions wrong;
  wrong.clips_path = o.out_path;  // an actions shard
  wrong.out_path = TempPath("never.arrow");
  const Status st = RunActionFit(wrong);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), StatusCode::kInvalidData) << st.ToString();
  EXPECT_NE(st.message().find(o.out_path), std::string::npos) << st.message();
  // The reason: what the shard is, what was expected, and a clips column it lacks.
  EXPECT_NE(st.message().find("declared 'clips' schema"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("it is a 'actions' shard"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("column 'wp_future'"), std::string::npos) << st.message();
  EXPECT_FALSE(std::filesystem::exists(wrong.out_path));
}

// integrate turns the fitted actions back into the clip's waypoints; report summarizes them.
TEST_F(ActionFitEndToEnd, IntegrateReproducesWaypointsAndReportSummarizes) {
  ActionFitOptions o;
  o.clips_path = clips_;
  o.out_path = TempPath("actions_for_integrate.arrow");
  ASSERT_TRUE(RunActionFit(o).ok());
  IntegrateOptions io;
  io.actions_path = o.out_path;
  io.clips_path = clips_;
  io.out_path = TempPath("predictions.arrow");
  const Status st = RunIntegrate(io);
  ASSERT_TRUE(st.ok()) << st.ToString();
  auto reader = ShardReader::Open(io.out_path).value();
  ASSERT_TRUE(CheckDeclared(reader->schema(), io.out_path, "predictions").ok());
  const RecordBatch batch = reader->ReadBatch(0).value();
  const auto list = AsList(batch.column(reader->schema().FieldIndex("waypoints"))).value();
  const auto xy = AsFlatFixedSizeList<double>(*list.child, 24).value();
  ASSERT_EQ(batch.num_rows, 3);
  for (int r = 0; r < 2; ++r) {
    ASSERT_EQ(list.size(r), 1) << r;
    for (int k = 0; k < 12; ++k) {
      EXPECT_NEAR(xy[list.begin(r) * 24 + 2 * k], rows_[r].wp_future[3 * k], 1e-3) << r << "/" << k;
      EXPECT_NEAR(xy[list.begin(r) * 24 + 2 * k + 1], rows_[r].wp_future[3 * k + 1], 1e-3) << r << "/" << k;
    }
  }
  EXPECT_EQ(list.size(2), 0);  // the NaN row has no candidate

  ReportOptions ro;
  ro.actions_path = o.out_path;
  const auto text = RunReport(ro);
  ASSERT_TRUE(text.ok()) << text.status().ToString();
  EXPECT_NE(text->find("3 rows"), std::string::npos) << *text;
  EXPECT_NE(text->find("invalid_input  1"), std::string::npos) << *text;
  // The ADE line's count and mean are those of the shard's own fit_ade_m column (the NaN row has none).
  const auto rows = ReadActions(*ShardReader::Open(o.out_path).value());
  const size_t at = text->find("round-trip ADE ");
  ASSERT_NE(at, std::string::npos) << *text;
  int n = 0;
  double mean = -1;
  ASSERT_EQ(std::sscanf(text->c_str() + at, "round-trip ADE n %d mean %lf", &n, &mean), 2) << *text;
  EXPECT_EQ(n, 2);
  EXPECT_NEAR(mean, (rows[0].ade_m + rows[1].ade_m) / 2, 5e-5) << *text;
}

// Writes an actions shard by hand: the declared columns plus fit_status, fit_ade_m and fit_final_m
// (a negative ade_m is a null, as for an invalid row).
struct HandActions {
  std::string token;
  std::vector<Control> actions;
  std::string status;
  double ade_m, final_m;
};

Status WriteActions(const std::string& path, const std::vector<HandActions>& rows) {
  NAVI_ASSIGN_OR_RETURN(const DeclaredSchema* declared, FindDeclaredSchema("actions"));
  Schema schema = declared->ToSchema();
  schema.fields.push_back({kColFitStatus, DataType::Utf8(), false, {}});
  schema.fields.push_back({kColFitAde, DataType::Float64(), true, {}});
  schema.fields.push_back({kColFitFinal, DataType::Float64(), true, {}});
  declared->BaseMetadata("action_test").StampOnto(&schema);
  NAVI_ASSIGN_OR_RETURN(auto w, ShardWriter::Open(path, schema));
  for (const HandActions& r : rows) {
    NAVI_RETURN_IF_ERROR(w->column<StringBuilder>("token").Append(r.token));
    auto& list = w->column<ListBuilder>("actions_future");
    list.Append();
    for (const Control& c : r.actions) {
      const double pair[2] = {c.accel_mps2, c.curvature_per_m};
      list.child_as<FixedSizeListBuilder>().AppendValues(pair);
    }
    NAVI_RETURN_IF_ERROR(w->column<StringBuilder>(kColFitStatus).Append(r.status));
    for (auto [name, v] : {std::pair{kColFitAde, r.ade_m}, std::pair{kColFitFinal, r.final_m}}) {
      auto& col = w->column<NumericBuilder<double>>(name);
      if (v < 0) {
        col.AppendNull();
      } else {
        col.Append(v);
      }
    }
    NAVI_RETURN_IF_ERROR(w->EndRows());
  }
  return w->Finish();
}

// Every number of the report, worked out by hand from three rows (dt = 0.5 s):
//   a: a = 0, 1, 3; κ = 0, 0.01, 0.03  -> mean |jerk| (1 + 2) / 0.5 / 2 = 3, mean |κ rate| 0.03 / 0.5 / 2 = 0.03
//   b: a = 2, 2;    κ = 0, -0.02       -> mean |jerk| 0,                     mean |κ rate| 0.02 / 0.5 / 1 = 0.04
//   c: no actions (invalid_input): no ADE, no smoothness
// ADE {0.1, 0.3}: mean 0.2, nearest-rank p50 0.1, p90 0.3; final {0.4, 0.2}: mean 0.3, p50 0.2, p90 0.4;
// jerk {3, 0}: mean 1.5, p50 0, p90 3; κ rate {0.03, 0.04}: mean 0.035, p50 0.03, p90 0.04.
TEST(ActionFitReport, EveryLineHasItsHandComputedValues) {
  const std::string path = TempPath("hand_actions.arrow");
  ASSERT_TRUE(WriteActions(path, {{"a", {{0, 0}, {1, 0.01}, {3, 0.03}}, "ok", 0.1, 0.4},
                                  {"b", {{2, 0}, {2, -0.02}}, "ok", 0.3, 0.2},
                                  {"c", {}, "invalid_input", -1, -1}})
                  .ok());
  ReportOptions ro;
  ro.actions_path = path;
  const auto text = RunReport(ro);
  ASSERT_TRUE(text.ok()) << text.status().ToString();
  const std::string expected = path + ": 3 rows\n"
      "  status ok             2\n"
      "  status invalid_input  1\n"
      "  round-trip ADE                 n      2  mean 0.2000  p50 0.1000  p90 0.3000  max 0.3000 m\n"
      "  round-trip error at last point n      2  mean 0.3000  p50 0.2000  p90 0.4000  max 0.4000 m\n"
      "  mean |jerk|                    n      2  mean 1.5000  p50 0.0000  p90 3.0000  max 3.0000 m/s^3\n"
      "  mean |curvature rate|          n      2  mean 0.0350  p50 0.0300  p90 0.0400  max 0.0400 1/(m s)\n";
  EXPECT_EQ(*text, expected);
}

TEST(ActionFitOptions, CheckRejectsMissingPathsAndNegativeLambdas) {
  ActionFitOptions o;
  Status st = o.Check();
  EXPECT_FALSE(st.ok());
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("--clips"), std::string::npos) << st.message();
  o.clips_path = "c.arrow";
  o.out_path = "a.arrow";
  st = o.Check();
  EXPECT_TRUE(st.ok()) << st.ToString();
  o.lambda_jerk = -1;
  st = o.Check();
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("lambda_jerk"), std::string::npos) << st.message();
  EXPECT_EQ(cli::ExitCodeFor(RunActionFit(o)), cli::kExitUsageError);
  o.mode = FitMode::kPaper;
  EXPECT_NE(o.Check().message().find("lambda_jerk"), std::string::npos);
}

TEST(ActionFitOptions, ModesByName) {
  EXPECT_EQ(ParseFitMode("paper").value(), FitMode::kPaper);
  EXPECT_EQ(ParseFitMode("consistent").value(), FitMode::kConsistent);
  EXPECT_STREQ(FitModeName(FitMode::kPaper), "paper");
  EXPECT_STREQ(FitModeName(FitMode::kConsistent), "consistent");
  const auto bad = ParseFitMode("exact");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("'exact'"), std::string::npos) << bad.status().message();
}

}  // namespace
}  // namespace navidrive::action
