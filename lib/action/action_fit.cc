#include "action/action_fit.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <span>
#include <vector>

#include <nlohmann/json.hpp>

#include "action/metrics.h"
#include "clip/clips_shard.h"
#include "clip/plausibility.h"
#include "clip/row_shards.h"
#include "nusc/geometry.h"
#include "shard/declared.h"
#include "shard/reader.h"
#include "shard/writer.h"
#include "util/file.h"
#include "util/hash.h"
#include "util/logging.h"
#include "util/progress.h"

namespace navidrive::action {

const char* FitModeName(FitMode mode) {
  for (const auto& [name, m] : kFitModes) {
    if (m == mode) return name;
  }
  return "?";
}

Result<FitMode> ParseFitMode(std::string_view name) {
  for (const auto& [n, mode] : kFitModes) {
    if (name == n) return mode;
  }
  return Status::InvalidArgument("--mode '{}': expected paper or consistent", name);
}

PaperFitOptions ActionFitOptions::paper() const {
  PaperFitOptions o;
  o.lambda_jerk = lambda_jerk;
  o.lambda_curvature_rate = lambda_curvature_rate;
  return o;
}

ConsistentFitOptions ActionFitOptions::consistent() const {
  ConsistentFitOptions o;
  o.lambda_jerk = lambda_jerk;
  o.lambda_curvature_rate = lambda_curvature_rate;
  return o;
}

Status ActionFitOptions::Check() const {
  if (clips_path.empty()) return Status::InvalidArgument("--clips is required");
  if (out_path.empty()) return Status::InvalidArgument("--out is required");
  NAVI_RETURN_IF_ERROR(CheckOutputsDistinct({{"--out", out_path}}, {{"--clips", clips_path}}));
  return mode == FitMode::kPaper ? paper().Check() : consistent().Check();
}

std::string ActionFitOptions::ParamsJson() const {
  nlohmann::ordered_json p;
  p["mode"] = FitModeName(mode);
  p["dt_s"] = kDtS;
  p["lambda_jerk"] = lambda_jerk;
  p["lambda_curvature_rate"] = lambda_curvature_rate;
  if (mode == FitMode::kConsistent) {
    const ConsistentFitOptions c = consistent();
    p["lambda_initial_accel"] = c.lambda_initial_accel;
    p["lambda_curvature"] = c.lambda_curvature;
    p["max_abs_accel_mps2"] = c.max_abs_accel_mps2;
    p["max_abs_curvature_per_m"] = c.max_abs_curvature_per_m;
    p["max_iterations"] = c.max_iterations;
  }
  p["num_actions"] = mode == FitMode::kPaper ? kNumPaperActions : kNumFuture;
  p["num_past_actions"] = mode == FitMode::kPaper ? kNumPast - 1 : kNumPast;
  return p.dump();
}

namespace {

using namespace navidrive::shard;

Schema ActionsSchema(const ActionFitOptions& options, const std::string& clips_hash) {
  const DeclaredSchema* declared = FindDeclaredSchema("actions").value();
  Schema schema = declared->ToSchema();
  schema.fields.push_back({kColFitStatus, DataType::Utf8(), false, {}});
  schema.fields.push_back({kColFitDetail, DataType::Utf8(), false, {}});
  schema.fields.push_back({kColFitAde, DataType::Float64(), true, {{"unit", "m"}}});
  schema.fields.push_back({kColFitFinal, DataType::Float64(), true, {{"unit", "m"}}});
  // Same type as the declared actions_future.
  schema.fields.push_back({kColActionsPast, schema.fields[schema.FieldIndex("actions_future")].type, false,
                           {{"unit", "m/s^2, 1/m"}}});
  schema.fields.push_back({kColPastFitStatus, DataType::Utf8(), false, {}});
  schema.fields.push_back({kColPastFitAde, DataType::Float64(), true, {{"unit", "m"}}});
  ShardMetadata meta = declared->BaseMetadata("action-fit");
  meta.params_json = options.ParamsJson();
  meta.input_hashes = {{"clips", clips_hash}};
  if (!options.shard.is_whole()) meta.part = options.shard.ToString();
  meta.StampOnto(&schema);
  return schema;
}

// See kColPastFitAde.
double PastRoundTripAde(std::span<const Control> controls, std::span<const double> wp_past, double speed_mps) {
  const std::vector<State> states = IntegrateBackward(controls, speed_mps, kDtS);
  const int n = std::min<int>(static_cast<int>(states.size()), kNumPast);
  if (n == 0) return 0;
  double sum = 0;
  for (int j = 0; j < n; ++j) {
    const double* wp = &wp_past[3 * (kNumPast - 1 - j)];
    sum += std::hypot(states[j].x_m - wp[0], states[j].y_m - wp[1]);
  }
  return sum / n;
}

// The actions shard's builders, looked up once.
struct ActionColumns {
  explicit ActionColumns(ShardWriter& writer)
      : token(writer.column<StringBuilder>("token")),
        actions(writer.column<ListBuilder>("actions_future")),
        pairs(actions.child_as<FixedSizeListBuilder>()),
        status(writer.column<StringBuilder>(kColFitStatus)),
        detail(writer.column<StringBuilder>(kColFitDetail)),
        ade(writer.column<NumericBuilder<double>>(kColFitAde)),
        final_m(writer.column<NumericBuilder<double>>(kColFitFinal)),
        past(writer.column<ListBuilder>(kColActionsPast)),
        past_pairs(past.child_as<FixedSizeListBuilder>()),
        past_status(writer.column<StringBuilder>(kColPastFitStatus)),
        past_ade(writer.column<NumericBuilder<double>>(kColPastFitAde)) {}

  StringBuilder& token;
  ListBuilder& actions;
  FixedSizeListBuilder& pairs;
  StringBuilder& status;
  StringBuilder& detail;
  NumericBuilder<double>& ade;
  NumericBuilder<double>& final_m;
  ListBuilder& past;
  FixedSizeListBuilder& past_pairs;
  StringBuilder& past_status;
  NumericBuilder<double>& past_ade;
};

// One clip's inputs and both fits.
struct RowFit {
  FitInput input;
  PastFitInput past_input;
  bool has_nulls = false;   // null waypoints or ego state
  bool past_nulls = false;  // null wp_past, or has_nulls
  FitResult fit;
  FitResult past;
};

// Runs the fits of the whole actions shard: one clip at a time, counting the invalid ones.
class ActionFitter {
 public:
  ActionFitter(const ActionFitOptions& options, ActionColumns& columns)
      : options_(options), paper_(options.paper()), consistent_(options.consistent()), columns_(columns) {}

  Status AppendRow(const clip::ClipsBatch& batch, int64_t i, int64_t row);

  int64_t num_invalid() const { return num_invalid_; }
  const std::vector<double>& ades() const { return ades_; }

 private:
  RowFit Fit(const clip::ClipsBatch& batch, int64_t i) const;
  Status AppendFuture(const RowFit& r, int64_t row, std::string_view tok);
  Status AppendPast(const RowFit& r, int64_t row, std::string_view tok);

  const ActionFitOptions& options_;
  const PaperFitOptions paper_;
  const ConsistentFitOptions consistent_;
  ActionColumns& columns_;
  int64_t num_invalid_ = 0;
  std::vector<double> ades_;
};

RowFit ActionFitter::Fit(const clip::ClipsBatch& batch, int64_t i) const {
  RowFit r;
  r.input.wp_future = {batch.wp_future.row(i), static_cast<size_t>(clip::kFutureWidth)};
  // A null waypoint row or ego state reads as placeholder zeros; make it fail validation.
  r.has_nulls = !batch.wp_future.IsValid(i) || !batch.speed_mps.IsValid(i) || !batch.accel_mps2.IsValid(i);
  r.input.speed_mps = r.has_nulls ? std::nan("") : batch.speed_mps[i];
  r.input.accel_mps2 = batch.accel_mps2.at(i, 0);
  const bool paper = options_.mode == FitMode::kPaper;
  r.fit = paper ? FitPaper(r.input, paper_) : FitConsistent(r.input, consistent_);
  r.past_input.wp_past = {batch.wp_past.row(i), static_cast<size_t>(clip::kPastWidth)};
  r.past_nulls = !batch.wp_past.IsValid(i) || r.has_nulls;
  r.past_input.speed_mps = r.past_nulls ? std::nan("") : r.input.speed_mps;
  r.past_input.accel_mps2 = r.input.accel_mps2;
  r.past = paper ? FitPaperPast(r.past_input, paper_) : FitConsistentPast(r.past_input, consistent_);
  // Finite values no road holds (a corrupt pose or CAN message upstream) pass the fits' own checks.
  const std::string ego = clip::ImplausibleEgoState(r.input.speed_mps, r.input.accel_mps2, batch.accel_mps2.at(i, 1),
                                                    clip::PlausibilityBounds{});
  auto refuse_absurd = [&](const clip::Float64Rows& column, bool nulls, FitResult* f) {
    if (nulls || f->status == FitStatus::kInvalidInput) return;
    if (!ego.empty()) {
      *f = FitResult{FitStatus::kInvalidInput, fmt::format("clips row {}: {}", batch.first_row + i, ego), {}, 0};
      return;
    }
    if (const Status v = clip::CheckWaypoints(batch, column, i); !v.ok()) {
      *f = FitResult{FitStatus::kInvalidInput, v.message(), {}, 0};
    }
  };
  refuse_absurd(batch.wp_future, r.has_nulls, &r.fit);
  refuse_absurd(batch.wp_past, r.past_nulls, &r.past);
  return r;
}

void AppendControls(std::span<const Control> controls, FixedSizeListBuilder& pairs) {
  for (const Control& c : controls) {
    const double pair[2] = {c.accel_mps2, c.curvature_per_m};
    pairs.AppendValues(pair);
  }
}

Status ActionFitter::AppendFuture(const RowFit& r, int64_t row, std::string_view tok) {
  columns_.actions.Append();
  NAVI_RETURN_IF_ERROR(columns_.status.Append(FitStatusName(r.fit.status)));
  if (r.fit.status == FitStatus::kInvalidInput) {
    const std::string why = r.has_nulls ? std::string("null waypoints or ego state") : r.fit.detail;
    if (options_.strict) return Status::InvalidData("{}: row {} (token {}): {}", options_.clips_path, row, tok, why);
    log::Warn("{}: row {} (token {}): {}; written with status invalid_input and no actions", options_.clips_path,
              row, tok, why);
    ++num_invalid_;
    NAVI_RETURN_IF_ERROR(columns_.detail.Append(why));
    columns_.ade.AppendNull();
    columns_.final_m.AppendNull();
    return Status::Ok();
  }
  AppendControls(r.fit.controls, columns_.pairs);
  // The round trip a user of these actions gets: from the current pose, heading 0.
  const RoundTripError e = ComputeRoundTripError(r.fit.controls, r.input.wp_future, r.input.speed_mps);
  NAVI_RETURN_IF_ERROR(columns_.detail.Append(r.fit.detail));
  columns_.ade.Append(e.ade_m);
  columns_.final_m.Append(e.final_m);
  ades_.push_back(e.ade_m);
  return Status::Ok();
}

Status ActionFitter::AppendPast(const RowFit& r, int64_t row, std::string_view tok) {
  columns_.past.Append();
  NAVI_RETURN_IF_ERROR(columns_.past_status.Append(FitStatusName(r.past.status)));
  if (r.past.status != FitStatus::kInvalidInput) {
    AppendControls(r.past.controls, columns_.past_pairs);
    columns_.past_ade.Append(PastRoundTripAde(r.past.controls, r.past_input.wp_past, r.input.speed_mps));
    return Status::Ok();
  }
  // A row whose future fit failed was reported once already.
  if (r.fit.status != FitStatus::kInvalidInput) {
    const std::string why = r.past_nulls ? std::string("null wp_past or ego state") : r.past.detail;
    if (options_.strict) {
      return Status::InvalidData("{}: row {} (token {}): past actions: {}", options_.clips_path, row, tok, why);
    }
    log::Warn("{}: row {} (token {}): past actions: {}; written with past_fit_status invalid_input",
              options_.clips_path, row, tok, why);
  }
  columns_.past_ade.AppendNull();
  return Status::Ok();
}

Status ActionFitter::AppendRow(const clip::ClipsBatch& batch, int64_t i, int64_t row) {
  const RowFit r = Fit(batch, i);
  const std::string_view tok = batch.token.IsValid(i) ? batch.token[i] : std::string_view("<null>");
  NAVI_RETURN_IF_ERROR(columns_.token.Append(tok));
  NAVI_RETURN_IF_ERROR(AppendFuture(r, row, tok));
  return AppendPast(r, row, tok);
}

}  // namespace

Status RunActionFit(const ActionFitOptions& options) {
  NAVI_RETURN_IF_ERROR(options.Check());
  NAVI_ASSIGN_OR_RETURN(auto reader, clip::ClipsReader::Open(options.clips_path));
  NAVI_ASSIGN_OR_RETURN(const std::string clips_hash, HashFile(options.clips_path));
  NAVI_ASSIGN_OR_RETURN(auto writer, ShardWriter::Open(options.out_path, ActionsSchema(options, clips_hash)));
  ActionColumns columns(*writer);
  ActionFitter fitter(options, columns);

  const auto [row_begin, row_end] = options.shard.Range(reader->num_rows());
  Progress progress(fmt::format("action-fit ({})", FitModeName(options.mode)), row_end - row_begin, "clips");
  int64_t batch_base = 0;
  for (int b = 0; b < reader->num_batches(); ++b) {
    const int64_t batch_rows = reader->batch_rows(b);
    const int64_t lo = std::max(row_begin, batch_base), hi = std::min(row_end, batch_base + batch_rows);
    if (lo < hi) {
      NAVI_ASSIGN_OR_RETURN(clip::ClipsBatch batch, reader->ReadBatch(b));
      for (int64_t row = lo; row < hi; ++row) {
        NAVI_RETURN_IF_ERROR(fitter.AppendRow(batch, row - batch_base, row));
        NAVI_RETURN_IF_ERROR(writer->EndRows());
        progress.Add();
      }
    }
    batch_base += batch_rows;
  }
  NAVI_RETURN_IF_ERROR(writer->Finish());
  progress.Finish();
  const Distribution d = Summarize(fitter.ades());
  log::Info("wrote {} rows to {} ({} mode): round-trip ADE mean {:.3f} m, p50 {:.3f}, p90 {:.3f}, max {:.3f}; {} invalid",
            writer->rows_written(), options.out_path, FitModeName(options.mode), d.mean, d.p50, d.p90, d.max,
            fitter.num_invalid());
  return Status::Ok();
}

Status TimeOptions::Check() const {
  if (clips_path.empty()) return Status::InvalidArgument("--clips is required");
  if (repeat < 1) return Status::InvalidArgument("--repeat must be >= 1");
  return Status::Ok();
}

Result<std::string> RunTime(const TimeOptions& options) {
  NAVI_RETURN_IF_ERROR(options.Check());
  NAVI_ASSIGN_OR_RETURN(auto reader, clip::ClipsReader::Open(options.clips_path));
  std::vector<double> wp_future, wp_past, speed, accel;
  for (int b = 0; b < reader->num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(clip::ClipsBatch batch, reader->ReadBatch(b));
    const int64_t n = batch.num_rows;
    wp_future.insert(wp_future.end(), batch.wp_future.values, batch.wp_future.values + n * clip::kFutureWidth);
    wp_past.insert(wp_past.end(), batch.wp_past.values, batch.wp_past.values + n * clip::kPastWidth);
    for (int64_t i = 0; i < n; ++i) {
      speed.push_back(batch.speed_mps.IsValid(i) ? batch.speed_mps[i] : std::nan(""));
      accel.push_back(batch.accel_mps2.at(i, 0));
    }
  }
  const size_t n = speed.size();
  const PaperFitOptions paper;
  const ConsistentFitOptions consistent;
  std::vector<double> seconds;
  double checksum = 0;
  int64_t invalid = 0;
  for (int r = 0; r < options.repeat; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    for (size_t i = 0; i < n; ++i) {
      FitInput in;
      in.wp_future = {wp_future.data() + i * 3 * kNumFuture, static_cast<size_t>(3 * kNumFuture)};
      in.speed_mps = speed[i];
      in.accel_mps2 = accel[i];
      const FitResult fit = options.mode == FitMode::kPaper ? FitPaper(in, paper) : FitConsistent(in, consistent);
      if (fit.status == FitStatus::kInvalidInput) ++invalid;
      if (!fit.controls.empty()) checksum += fit.controls.back().accel_mps2;
      if (options.past) {
        PastFitInput p;
        p.wp_past = {wp_past.data() + i * 3 * kNumPast, static_cast<size_t>(3 * kNumPast)};
        p.speed_mps = speed[i];
        p.accel_mps2 = accel[i];
        const FitResult pf = options.mode == FitMode::kPaper ? FitPaperPast(p, paper) : FitConsistentPast(p, consistent);
        if (!pf.controls.empty()) checksum += pf.controls.back().accel_mps2;
      }
    }
    seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(seconds.begin(), seconds.end());
  const double best = seconds.front(), median = seconds[seconds.size() / 2];
  return fmt::format(
      "action-fit time: mode {}{}, {} windows, {} passes (1 thread): best {:.4f} s/pass = {:.0f} windows/s, "
      "median {:.4f} s = {:.0f} windows/s; {} invalid per pass; checksum {:.6g}\n",
      FitModeName(options.mode), options.past ? " + past" : "", n, options.repeat, best,
      static_cast<double>(n) / best, median, static_cast<double>(n) / median, invalid / options.repeat, checksum);
}

Status IntegrateOptions::Check() const {
  if (actions_path.empty()) return Status::InvalidArgument("--actions is required");
  if (clips_path.empty()) return Status::InvalidArgument("--clips is required");
  if (out_path.empty()) return Status::InvalidArgument("--out is required");
  return CheckOutputsDistinct({{"--out", out_path}}, {{"--actions", actions_path}, {"--clips", clips_path}});
}

Status ReportOptions::Check() const {
  if (actions_path.empty()) return Status::InvalidArgument("--actions is required");
  return Status::Ok();
}

namespace {

// Row-aligned (a, κ) lists of an actions shard, all batches.
struct ActionsTable {
  std::vector<std::string> tokens;
  std::vector<std::vector<Control>> actions;
  std::vector<std::string> status;  // empty when the shard has no fit_status column
  std::vector<double> ade_m, final_m;  // valid rows only
};

Result<ActionsTable> ReadActionsTable(const std::string& path) {
  NAVI_ASSIGN_OR_RETURN(clip::ActionRows rows, clip::ReadActions(path));
  NAVI_ASSIGN_OR_RETURN(auto reader, ShardReader::Open(path));
  const int col_status = reader->schema().FieldIndex(kColFitStatus);
  const int col_ade = reader->schema().FieldIndex(kColFitAde);
  const int col_final = reader->schema().FieldIndex(kColFitFinal);
  ActionsTable t;
  // Null strings read as empty ones.
  auto strings = [&](std::string_view column) -> Result<std::vector<std::string>> {
    NAVI_ASSIGN_OR_RETURN(auto values, ReadStringColumn(*reader, column));
    std::vector<std::string> out;
    out.reserve(values.size());
    for (auto& v : values) out.push_back(v ? std::move(*v) : std::string());
    return out;
  };
  for (auto& token : rows.tokens) t.tokens.push_back(token ? std::move(*token) : std::string());
  for (const auto& pairs : rows.pairs) {
    std::vector<Control> row;
    for (const auto& [a, kappa] : pairs) row.push_back({a, kappa});
    t.actions.push_back(std::move(row));
  }
  if (col_status >= 0) {
    NAVI_ASSIGN_OR_RETURN(t.status, strings(kColFitStatus));
  }
  for (int b = 0; b < reader->num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(RecordBatch batch, reader->ReadBatch(b));
    for (auto [col, out] : {std::pair{col_ade, &t.ade_m}, std::pair{col_final, &t.final_m}}) {
      if (col < 0) continue;
      NAVI_ASSIGN_OR_RETURN(NumericView<double> v, AsNumeric<double>(batch.column(col)));
      for (int64_t i = 0; i < batch.num_rows; ++i) {
        if (v.IsValid(i)) out->push_back(v[i]);
      }
    }
  }
  return t;
}

// A NaN, an infinity or 1e300 in an actions shard (or a speed that large) must not reach the
// predictions as if it were a trajectory.
bool Plausible(const double* xy) {
  for (int k = 0; k < 2 * kNumFuture; ++k) {
    if (!std::isfinite(xy[k]) || std::abs(xy[k]) > nusc::kMaxCoordinateM) return false;
  }
  return true;
}

}  // namespace

Status RunIntegrate(const IntegrateOptions& options) {
  NAVI_RETURN_IF_ERROR(options.Check());
  NAVI_ASSIGN_OR_RETURN(ActionsTable actions, ReadActionsTable(options.actions_path));
  NAVI_ASSIGN_OR_RETURN(auto clips, clip::ClipsReader::Open(options.clips_path));
  if (clips->num_rows() != static_cast<int64_t>(actions.tokens.size())) {
    return Status::InvalidData("{} has {} rows but {} has {}: shards of one run must be row-aligned",
                               options.actions_path, actions.tokens.size(), options.clips_path, clips->num_rows());
  }
  NAVI_ASSIGN_OR_RETURN(const DeclaredSchema* declared, FindDeclaredSchema("predictions"));
  Schema schema = declared->ToSchema();
  ShardMetadata meta = declared->BaseMetadata("action-fit");
  meta.params_json = nlohmann::ordered_json{{"subcommand", "integrate"}, {"dt_s", kDtS}}.dump();
  NAVI_ASSIGN_OR_RETURN(const std::string actions_hash, HashFile(options.actions_path));
  NAVI_ASSIGN_OR_RETURN(const std::string clips_hash, HashFile(options.clips_path));
  meta.input_hashes = {{"actions", actions_hash}, {"clips", clips_hash}};
  meta.StampOnto(&schema);
  NAVI_ASSIGN_OR_RETURN(auto writer, ShardWriter::Open(options.out_path, schema));
  auto& out_token = writer->column<StringBuilder>("token");
  auto& out_wp = writer->column<ListBuilder>("waypoints");
  auto& out_candidates = out_wp.child_as<FixedSizeListBuilder>();
  int64_t row = 0, extended = 0, unusable = 0;
  std::string first_unusable;
  for (int b = 0; b < clips->num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(clip::ClipsBatch batch, clips->ReadBatch(b));
    const StringView& token = batch.token;
    const NumericView<double>& speed = batch.speed_mps;
    for (int64_t i = 0; i < batch.num_rows; ++i, ++row) {
      if (token[i] != actions.tokens[row]) {
        return Status::InvalidData("row {}: token {} in {} but {} in {}: shards are not row-aligned", row,
                                   actions.tokens[row], options.actions_path, token[i], options.clips_path);
      }
      NAVI_RETURN_IF_ERROR(out_token.Append(token[i]));
      out_wp.Append();
      std::vector<Control> controls = actions.actions[row];
      if (!controls.empty() && std::isfinite(speed[i])) {
        if (static_cast<int>(controls.size()) < kNumFuture) ++extended;
        while (static_cast<int>(controls.size()) < kNumFuture) controls.push_back(controls.back());
        controls.resize(kNumFuture);
        double xy[2 * kNumFuture];
        IntegrateXy({0, 0, 0, speed[i]}, controls, kDtS, xy);
        if (Plausible(xy)) {
          out_candidates.AppendValues(xy);
        } else if (unusable++ == 0) {
          first_unusable = fmt::format("row {} (token {})", row, token[i]);
        }
      }
      NAVI_RETURN_IF_ERROR(writer->EndRows());
    }
  }
  NAVI_RETURN_IF_ERROR(writer->Finish());
  if (unusable > 0) {
    log::Warn("{}: {} rows integrate to a waypoint that is not finite or beyond {} m (first: {}); they are written "
              "with no candidate, which eval-l2 excludes as no_candidates",
              options.actions_path, unusable, nusc::kMaxCoordinateM, first_unusable);
  }
  if (extended > 0) log::Info("{} rows had fewer than 12 actions and were extended by holding the last one", extended);
  log::Info("wrote {} rows to {}", writer->rows_written(), options.out_path);
  return Status::Ok();
}

Result<std::string> RunReport(const ReportOptions& options) {
  NAVI_RETURN_IF_ERROR(options.Check());
  NAVI_ASSIGN_OR_RETURN(ActionsTable t, ReadActionsTable(options.actions_path));
  std::vector<double> jerk, curvature_rate;
  for (const auto& row : t.actions) {
    if (row.size() < 2) continue;
    jerk.push_back(MeanAbsJerk(row));
    double sum = 0;
    for (size_t k = 0; k + 1 < row.size(); ++k) sum += std::abs(row[k + 1].curvature_per_m - row[k].curvature_per_m);
    curvature_rate.push_back(sum / kDtS / static_cast<double>(row.size() - 1));
  }
  std::string out = fmt::format("{}: {} rows\n", options.actions_path, t.tokens.size());
  std::vector<std::pair<std::string, int>> counts;
  for (const std::string& s : t.status) {
    auto it = std::find_if(counts.begin(), counts.end(), [&](const auto& c) { return c.first == s; });
    if (it == counts.end()) counts.emplace_back(s, 1); else ++it->second;
  }
  for (const auto& [s, n] : counts) out += fmt::format("  status {:<14} {}\n", s, n);
  auto line = [&](const char* name, const char* unit, std::vector<double> v) {
    const Distribution d = Summarize(std::move(v));
    out += fmt::format("  {:<30} n {:>6}  mean {:.4f}  p50 {:.4f}  p90 {:.4f}  max {:.4f} {}\n", name, d.n, d.mean,
                       d.p50, d.p90, d.max, unit);
  };
  line("round-trip ADE", "m", t.ade_m);
  line("round-trip error at last point", "m", t.final_m);
  line("mean |jerk|", "m/s^3", jerk);
  line("mean |curvature rate|", "1/(m s)", curvature_rate);
  return out;
}

}  // namespace navidrive::action
