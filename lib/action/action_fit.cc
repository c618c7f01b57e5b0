#include "action/action_fit.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <nlohmann/json.hpp>

#include "action/metrics.h"
#include "clip/clips_shard.h"
#include "clip/row_shards.h"
#include "shard/declared.h"
#include "shard/reader.h"
#include "shard/writer.h"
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
  if (out_path == clips_path) return Status::InvalidArgument("--out must differ from --clips");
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

}  // namespace

Status RunActionFit(const ActionFitOptions& options) {
  RETURN_IF_ERROR(options.Check());
  ASSIGN_OR_RETURN(auto reader, clip::ClipsReader::Open(options.clips_path));
  ASSIGN_OR_RETURN(const std::string clips_hash, HashFile(options.clips_path));

  ASSIGN_OR_RETURN(auto writer, ShardWriter::Open(options.out_path, ActionsSchema(options, clips_hash)));
  auto& out_token = writer->column<StringBuilder>("token");
  auto& out_actions = writer->column<ListBuilder>("actions_future");
  auto& out_pairs = out_actions.child_as<FixedSizeListBuilder>();
  auto& out_status = writer->column<StringBuilder>(kColFitStatus);
  auto& out_detail = writer->column<StringBuilder>(kColFitDetail);
  auto& out_ade = writer->column<NumericBuilder<double>>(kColFitAde);
  auto& out_final = writer->column<NumericBuilder<double>>(kColFitFinal);
  auto& out_past = writer->column<ListBuilder>(kColActionsPast);
  auto& out_past_pairs = out_past.child_as<FixedSizeListBuilder>();
  auto& out_past_status = writer->column<StringBuilder>(kColPastFitStatus);
  auto& out_past_ade = writer->column<NumericBuilder<double>>(kColPastFitAde);

  const auto [row_begin, row_end] = options.shard.Range(reader->num_rows());
  const PaperFitOptions paper = options.paper();
  const ConsistentFitOptions consistent = options.consistent();
  Progress progress(fmt::format("action-fit ({})", FitModeName(options.mode)), row_end - row_begin, "clips");
  int64_t num_invalid = 0;
  std::vector<double> ades;
  int64_t batch_base = 0;
  for (int b = 0; b < reader->num_batches(); ++b) {
    const int64_t batch_rows = reader->batch_rows(b);
    const int64_t lo = std::max(row_begin, batch_base), hi = std::min(row_end, batch_base + batch_rows);
    if (lo >= hi) {
      batch_base += batch_rows;
      continue;
    }
    ASSIGN_OR_RETURN(clip::ClipsBatch batch, reader->ReadBatch(b));
    const StringView& token = batch.token;
    for (int64_t row = lo; row < hi; ++row) {
      const int64_t i = row - batch_base;
      FitInput input;
      input.wp_future = {batch.wp_future.row(i), static_cast<size_t>(clip::kFutureWidth)};
      // A null waypoint row or ego state reads as placeholder zeros; make it fail validation.
      const bool has_nulls = !batch.wp_future.IsValid(i) || !batch.speed_mps.IsValid(i) || !batch.accel_mps2.IsValid(i);
      input.speed_mps = has_nulls ? std::nan("") : batch.speed_mps[i];
      input.accel_mps2 = batch.accel_mps2.at(i, 0);
      const FitResult fit = options.mode == FitMode::kPaper ? FitPaper(input, paper) : FitConsistent(input, consistent);
      PastFitInput past_input;
      past_input.wp_past = {batch.wp_past.row(i), static_cast<size_t>(clip::kPastWidth)};
      const bool past_nulls = !batch.wp_past.IsValid(i) || has_nulls;
      past_input.speed_mps = past_nulls ? std::nan("") : input.speed_mps;
      past_input.accel_mps2 = input.accel_mps2;
      const FitResult past =
          options.mode == FitMode::kPaper ? FitPaperPast(past_input, paper) : FitConsistentPast(past_input, consistent);

      const std::string_view tok = token.IsValid(i) ? token[i] : std::string_view("<null>");
      RETURN_IF_ERROR(out_token.Append(tok));
      out_actions.Append();
      RETURN_IF_ERROR(out_status.Append(FitStatusName(fit.status)));
      if (fit.status == FitStatus::kInvalidInput) {
        const std::string why = has_nulls ? std::string("null waypoints or ego state") : fit.detail;
        if (options.strict) {
          return Status::InvalidData("{}: row {} (token {}): {}", options.clips_path, row, tok, why);
        }
        log::Warn("{}: row {} (token {}): {}; written with status invalid_input and no actions",
                  options.clips_path, row, tok, why);
        ++num_invalid;
        RETURN_IF_ERROR(out_detail.Append(why));
        out_ade.AppendNull();
        out_final.AppendNull();
      } else {
        for (const Control& c : fit.controls) {
          const double pair[2] = {c.accel_mps2, c.curvature_per_m};
          out_pairs.AppendValues(pair);
        }
        // The round trip a user of these actions gets: from the current pose, heading 0.
        const RoundTripError e = ComputeRoundTripError(fit.controls, input.wp_future, input.speed_mps);
        RETURN_IF_ERROR(out_detail.Append(fit.detail));
        out_ade.Append(e.ade_m);
        out_final.Append(e.final_m);
        ades.push_back(e.ade_m);
      }
      out_past.Append();
      RETURN_IF_ERROR(out_past_status.Append(FitStatusName(past.status)));
      if (past.status == FitStatus::kInvalidInput) {
        if (fit.status != FitStatus::kInvalidInput) {
          const std::string why = past_nulls ? std::string("null wp_past or ego state") : past.detail;
          if (options.strict) {
            return Status::InvalidData("{}: row {} (token {}): past actions: {}", options.clips_path, row, tok, why);
          }
          log::Warn("{}: row {} (token {}): past actions: {}; written with past_fit_status invalid_input",
                    options.clips_path, row, tok, why);
        }
        out_past_ade.AppendNull();
      } else {
        for (const Control& c : past.controls) {
          const double pair[2] = {c.accel_mps2, c.curvature_per_m};
          out_past_pairs.AppendValues(pair);
        }
        out_past_ade.Append(PastRoundTripAde(past.controls, past_input.wp_past, input.speed_mps));
      }
      RETURN_IF_ERROR(writer->EndRows());
      progress.Add();
    }
    batch_base += batch_rows;
  }
  RETURN_IF_ERROR(writer->Finish());
  progress.Finish();
  const Distribution d = Summarize(ades);
  log::Info("wrote {} rows to {} ({} mode): round-trip ADE mean {:.3f} m, p50 {:.3f}, p90 {:.3f}, max {:.3f}; {} invalid",
            writer->rows_written(), options.out_path, FitModeName(options.mode), d.mean, d.p50, d.p90, d.max,
            num_invalid);
  return Status::Ok();
}

Status TimeOptions::Check() const {
  if (clips_path.empty()) return Status::InvalidArgument("--clips is required");
  if (repeat < 1) return Status::InvalidArgument("--repeat must be >= 1");
  return Status::Ok();
}

Result<std::string> RunTime(const TimeOptions& options) {
  RETURN_IF_ERROR(options.Check());
  ASSIGN_OR_RETURN(auto reader, clip::ClipsReader::Open(options.clips_path));
  std::vector<double> wp_future, wp_past, speed, accel;
  for (int b = 0; b < reader->num_batches(); ++b) {
    ASSIGN_OR_RETURN(clip::ClipsBatch batch, reader->ReadBatch(b));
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
  return Status::Ok();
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
  ASSIGN_OR_RETURN(clip::ActionRows rows, clip::ReadActions(path));
  ASSIGN_OR_RETURN(auto reader, ShardReader::Open(path));
  const int col_status = reader->schema().FieldIndex(kColFitStatus);
  const int col_ade = reader->schema().FieldIndex(kColFitAde);
  const int col_final = reader->schema().FieldIndex(kColFitFinal);
  ActionsTable t;
  // Null strings read as empty ones.
  auto strings = [&](std::string_view column) -> Result<std::vector<std::string>> {
    ASSIGN_OR_RETURN(auto values, ReadStringColumn(*reader, column));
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
    ASSIGN_OR_RETURN(t.status, strings(kColFitStatus));
  }
  for (int b = 0; b < reader->num_batches(); ++b) {
    ASSIGN_OR_RETURN(RecordBatch batch, reader->ReadBatch(b));
    for (auto [col, out] : {std::pair{col_ade, &t.ade_m}, std::pair{col_final, &t.final_m}}) {
      if (col < 0) continue;
      ASSIGN_OR_RETURN(NumericView<double> v, AsNumeric<double>(batch.column(col)));
      for (int64_t i = 0; i < batch.num_rows; ++i) {
        if (v.IsValid(i)) out->push_back(v[i]);
      }
    }
  }
  return t;
}

}  // namespace

Status RunIntegrate(const IntegrateOptions& options) {
  RETURN_IF_ERROR(options.Check());
  ASSIGN_OR_RETURN(ActionsTable actions, ReadActionsTable(options.actions_path));
  ASSIGN_OR_RETURN(auto clips, clip::ClipsReader::Open(options.clips_path));
  if (clips->num_rows() != static_cast<int64_t>(actions.tokens.size())) {
    return Status::InvalidData("{} has {} rows but {} has {}: shards of one run must be row-aligned",
                               options.actions_path, actions.tokens.size(), options.clips_path, clips->num_rows());
  }
  ASSIGN_OR_RETURN(const DeclaredSchema* declared, FindDeclaredSchema("predictions"));
  Schema schema = declared->ToSchema();
  ShardMetadata meta = declared->BaseMetadata("action-fit");
  meta.params_json = nlohmann::ordered_json{{"subcommand", "integrate"}, {"dt_s", kDtS}}.dump();
  ASSIGN_OR_RETURN(const std::string actions_hash, HashFile(options.actions_path));
  ASSIGN_OR_RETURN(const std::string clips_hash, HashFile(options.clips_path));
  meta.input_hashes = {{"actions", actions_hash}, {"clips", clips_hash}};
  meta.StampOnto(&schema);
  ASSIGN_OR_RETURN(auto writer, ShardWriter::Open(options.out_path, schema));
  auto& out_token = writer->column<StringBuilder>("token");
  auto& out_wp = writer->column<ListBuilder>("waypoints");
  auto& out_candidates = out_wp.child_as<FixedSizeListBuilder>();
  int64_t row = 0, extended = 0;
  for (int b = 0; b < clips->num_batches(); ++b) {
    ASSIGN_OR_RETURN(clip::ClipsBatch batch, clips->ReadBatch(b));
    const StringView& token = batch.token;
    const NumericView<double>& speed = batch.speed_mps;
    for (int64_t i = 0; i < batch.num_rows; ++i, ++row) {
      if (token[i] != actions.tokens[row]) {
        return Status::InvalidData("row {}: token {} in {} but {} in {}: shards are not row-aligned", row,
                                   actions.tokens[row], options.actions_path, token[i], options.clips_path);
      }
      RETURN_IF_ERROR(out_token.Append(token[i]));
      out_wp.Append();
      std::vector<Control> controls = actions.actions[row];
      if (!controls.empty() && std::isfinite(speed[i])) {
        if (static_cast<int>(controls.size()) < kNumFuture) ++extended;
        while (static_cast<int>(controls.size()) < kNumFuture) controls.push_back(controls.back());
        controls.resize(kNumFuture);
        double xy[2 * kNumFuture];
        IntegrateXy({0, 0, 0, speed[i]}, controls, kDtS, xy);
        out_candidates.AppendValues(xy);
      }
      RETURN_IF_ERROR(writer->EndRows());
    }
  }
  RETURN_IF_ERROR(writer->Finish());
  if (extended > 0) log::Info("{} rows had fewer than 12 actions and were extended by holding the last one", extended);
  log::Info("wrote {} rows to {}", writer->rows_written(), options.out_path);
  return Status::Ok();
}

Result<std::string> RunReport(const ReportOptions& options) {
  RETURN_IF_ERROR(options.Check());
  ASSIGN_OR_RETURN(ActionsTable t, ReadActionsTable(options.actions_path));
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
