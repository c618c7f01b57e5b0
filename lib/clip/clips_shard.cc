#include "clip/clips_shard.h"

#include <algorithm>
#include <cmath>

#include <fmt/core.h>

#include "shard/builder.h"
#include "nusc/geometry.h"
#include "shard/declared.h"

namespace navidrive::clip {
namespace {

constexpr char kKind[] = "clips";

enum Required { kToken, kSceneName, kTimestamp, kWpPast, kWpFuture, kSpeed, kAccel, kYawRate, kEgoStateSource };
constexpr const char* kRequiredNames[kNumRequiredColumns] = {
    "token", "scene_name", "timestamp_us", "wp_past", "wp_future", "speed_mps", "accel_mps2", "yaw_rate_rps",
    "ego_state_source"};
constexpr const char* kOptionalNames[kNumOptionalColumns] = {
    "scene_token", "location", "ego_pose_world", "lidar_path", "keyframe_time_s", "image_paths", "cam_intrinsic",
    "cam_extrinsic", "agents", "keyframe_valid"};

// The agents struct's fields, in declared order.
enum AgentField { kFrame, kInstance, kCategory, kX, kY, kZ, kWidth, kLength, kHeight, kYaw, kVisibility };

// import-navidrive's image_paths: what the released records list, as they list it.
constexpr char kAsListedDescription[] = "image paths as the record lists them";

shard::DataType AsListedImagePaths() { return shard::DataType::List(shard::DataType::Utf8(), false); }

int Index(ClipsColumn c) { return static_cast<int>(c); }

Result<const shard::DeclaredSchema*> Declared() { return shard::FindDeclaredSchema(kKind); }

Result<Float64Rows> AsRows(const shard::ArrayData& column, int width, const std::string& path) {
  auto values = shard::AsFlatFixedSizeList<double>(column, width);
  if (!values.ok()) return values.status().WithContext(path);
  return Float64Rows{&column, values->values, width};
}

Result<shard::StringView> AsStrings(const shard::ArrayData& column, const std::string& path) {
  auto view = shard::AsString(column);
  if (!view.ok()) return view.status().WithContext(path);
  return *view;
}

Result<ImagePathsView> AsImagePaths(const shard::ArrayData& column, const std::string& path) {
  ImagePathsView v;
  v.array = &column;
  if (column.type().id == shard::TypeId::kFixedSizeList) {
    v.list_size = column.type().list_size;
  } else {
    v.offsets = reinterpret_cast<const int32_t*>(column.values.data);
  }
  NAVI_ASSIGN_OR_RETURN(v.paths, AsStrings(column.children.at(0), path));
  return v;
}

Result<AgentsView> AsAgents(const shard::ArrayData& column, const std::string& path) {
  auto list = shard::AsList(column);
  if (!list.ok()) return list.status().WithContext(path);
  AgentsView a;
  a.list = *list;
  const std::vector<shard::ArrayData>& f = a.list.child->children;
  auto doubles = [&](AgentField k) { return shard::AsNumeric<double>(f.at(k)); };
  auto status = [&]() -> Status {
    NAVI_ASSIGN_OR_RETURN(a.frame, shard::AsNumeric<int8_t>(f.at(kFrame)));
    NAVI_ASSIGN_OR_RETURN(a.instance_token, shard::AsString(f.at(kInstance)));
    NAVI_ASSIGN_OR_RETURN(a.category, shard::AsString(f.at(kCategory)));
    NAVI_ASSIGN_OR_RETURN(a.x, doubles(kX));
    NAVI_ASSIGN_OR_RETURN(a.y, doubles(kY));
    NAVI_ASSIGN_OR_RETURN(a.z, doubles(kZ));
    NAVI_ASSIGN_OR_RETURN(a.width, doubles(kWidth));
    NAVI_ASSIGN_OR_RETURN(a.length, doubles(kLength));
    NAVI_ASSIGN_OR_RETURN(a.height, doubles(kHeight));
    NAVI_ASSIGN_OR_RETURN(a.yaw, doubles(kYaw));
    NAVI_ASSIGN_OR_RETURN(a.visibility, shard::AsNumeric<int8_t>(f.at(kVisibility)));
    return Status::Ok();
  }();
  if (!status.ok()) return status.WithContext(path);
  return a;
}

// nusc-slice writes every nested item as not null except image_paths' (absent cameras); the
// declaration's type grammar has no nullability, so it is set here.
void MarkItemsNotNull(shard::DataType* type) {
  for (shard::Field& child : type->children) {
    child.nullable = false;
    MarkItemsNotNull(&child.type);
  }
}

shard::Field OptionalField(const shard::DeclaredColumn& c, ClipsColumn column, ImagePathsLayout layout) {
  shard::Field f{c.name, c.type, c.nullable, {}};
  if (column == ClipsColumn::kImagePaths && layout == ImagePathsLayout::kAsListed) {
    f.type = AsListedImagePaths();
    f.metadata.emplace_back("description", kAsListedDescription);
    return f;
  }
  if (column != ClipsColumn::kImagePaths) MarkItemsNotNull(&f.type);
  f.metadata.emplace_back("description", c.description);
  if (!c.unit.empty()) f.metadata.emplace_back("unit", c.unit);
  if (!c.frame.empty()) f.metadata.emplace_back("frame", c.frame);
  return f;
}

// A NaN, an infinity or a position no road holds would pass through every stage as a number;
// the shard refuses it where it is written, with the token that carries it.
struct RequiredValues {
  const double* wp_past;
  const double* wp_future;
  double speed_mps;
  const double* accel_mps2;
  double yaw_rate_rps;
};

Status CheckRequiredValues(const RequiredValues& r, int64_t index, std::string_view token) {
  auto bad = [&](const char* column, int k, double v, std::string_view why) {
    return Status::InvalidData("clips row {} (token {}): {}[{}] = {} {}", index, token, column, k, v, why);
  };
  auto check = [&](const char* column, const double* v, int width, bool positions) -> Status {
    for (int k = 0; k < width; ++k) {
      if (!std::isfinite(v[k])) return bad(column, k, v[k], "is not a finite number");
      const bool position = positions && k % kValuesPerWaypoint != 2;
      if (position && std::abs(v[k]) > nusc::kMaxCoordinateM) {
        return bad(column, k, v[k], fmt::format("lies beyond {} m of the ego", nusc::kMaxCoordinateM));
      }
    }
    return Status::Ok();
  };
  NAVI_RETURN_IF_ERROR(check("wp_past", r.wp_past, kPastWidth, true));
  NAVI_RETURN_IF_ERROR(check("wp_future", r.wp_future, kFutureWidth, true));
  NAVI_RETURN_IF_ERROR(check("speed_mps", &r.speed_mps, 1, false));
  NAVI_RETURN_IF_ERROR(check("accel_mps2", r.accel_mps2, kAccelWidth, false));
  return check("yaw_rate_rps", &r.yaw_rate_rps, 1, false);
}

}  // namespace

const char* ClipsColumnName(ClipsColumn column) { return kOptionalNames[Index(column)]; }

// ---- reading ----

int64_t ImagePathsView::size(int64_t i) const {
  if (!array->IsValid(i)) return 0;
  return offsets ? offsets[i + 1] - offsets[i] : list_size;
}

std::string_view ImagePathsView::entry(int64_t i, int64_t k) const { return paths[begin(i) + k]; }

std::optional<std::string_view> ImagePathsView::camera(int64_t i, int k) const {
  if (size(i) != kNumCameras) return std::nullopt;
  const int64_t item = begin(i) + k;
  if (!paths.IsValid(item)) return std::nullopt;
  return paths[item];
}

Result<std::unique_ptr<ClipsReader>> ClipsReader::Open(const std::string& path, shard::ReaderOptions options) {
  std::unique_ptr<ClipsReader> r(new ClipsReader());
  options.check_utf8 = true;
  NAVI_ASSIGN_OR_RETURN(r->shard_, shard::ShardReader::Open(path, options));
  NAVI_RETURN_IF_ERROR(shard::CheckDeclared(r->shard_->schema(), path, kKind));
  NAVI_RETURN_IF_ERROR(r->ResolveColumns());
  int64_t first = 0;
  for (int b = 0; b < r->num_batches(); ++b) {
    r->first_rows_.push_back(first);
    first += r->batch_rows(b);
  }
  return r;
}

Status ClipsReader::ResolveColumns() {
  for (int c = 0; c < kNumRequiredColumns; ++c) {
    NAVI_ASSIGN_OR_RETURN(required_index_[c], shard_->ColumnIndex(kRequiredNames[c]));
  }
  NAVI_ASSIGN_OR_RETURN(const shard::DeclaredSchema* declared, Declared());
  const shard::Schema& schema = shard_->schema();
  for (int c = 0; c < kNumOptionalColumns; ++c) {
    const int i = schema.FieldIndex(kOptionalNames[c]);
    optional_index_[c] = i;
    if (i < 0) continue;
    const shard::DeclaredColumn* want = declared->FindColumn(kOptionalNames[c]);
    NAVI_CHECK_MSG(want != nullptr, std::string("schemas/clips.json does not declare ") + kOptionalNames[c]);
    const shard::DataType& type = schema.fields[i].type;
    if (type.Equals(want->type)) continue;
    const bool image_paths = static_cast<ClipsColumn>(c) == ClipsColumn::kImagePaths;
    if (image_paths && type.Equals(AsListedImagePaths())) continue;
    return Status::InvalidData("{}: column '{}' is {}, expected {}{}", path(), kOptionalNames[c], type.ToString(),
                               want->type.ToString(), image_paths ? " or list<utf8>" : "");
  }
  return Status::Ok();
}

Result<ClipsBatch> ClipsReader::ReadBatch(int b) const {
  ClipsBatch out;
  NAVI_ASSIGN_OR_RETURN(out.batch, shard_->ReadBatch(b));
  out.first_row = first_rows_.at(b);
  out.num_rows = out.batch.num_rows;
  NAVI_RETURN_IF_ERROR(shard::CheckDeclaredNotNull(out.batch, shard_->schema(), path(), kKind, out.first_row));
  NAVI_RETURN_IF_ERROR(ReadRequired(&out));
  NAVI_RETURN_IF_ERROR(ReadOptional(&out));
  NAVI_RETURN_IF_ERROR(RefusePartial(out));
  return out;
}

Status ClipsReader::ReadRequired(ClipsBatch* out) const {
  const std::string& p = path();
  auto column = [&](Required c) -> const shard::ArrayData& { return out->batch.column(required_index_[c]); };
  auto numeric = [&](Required c) -> Result<shard::NumericView<double>> {
    auto v = shard::AsNumeric<double>(column(c));
    if (!v.ok()) return v.status().WithContext(p);
    return v;
  };
  NAVI_ASSIGN_OR_RETURN(out->token, AsStrings(column(kToken), p));
  NAVI_ASSIGN_OR_RETURN(out->scene_name, AsStrings(column(kSceneName), p));
  auto ts = shard::AsNumeric<int64_t>(column(kTimestamp));
  if (!ts.ok()) return ts.status().WithContext(p);
  out->timestamp_us = *ts;
  NAVI_ASSIGN_OR_RETURN(out->wp_past, AsRows(column(kWpPast), kPastWidth, p));
  NAVI_ASSIGN_OR_RETURN(out->wp_future, AsRows(column(kWpFuture), kFutureWidth, p));
  NAVI_ASSIGN_OR_RETURN(out->speed_mps, numeric(kSpeed));
  NAVI_ASSIGN_OR_RETURN(out->accel_mps2, AsRows(column(kAccel), kAccelWidth, p));
  NAVI_ASSIGN_OR_RETURN(out->yaw_rate_rps, numeric(kYawRate));
  NAVI_ASSIGN_OR_RETURN(out->ego_state_source, AsStrings(column(kEgoStateSource), p));
  return Status::Ok();
}

Status ClipsReader::ReadOptional(ClipsBatch* out) const {
  const std::string& p = path();
  auto column = [&](ClipsColumn c) -> const shard::ArrayData* {
    const int i = optional_index_[Index(c)];
    return i < 0 ? nullptr : &out->batch.column(i);
  };
  auto strings = [&](ClipsColumn c, std::optional<shard::StringView>* view) -> Status {
    const shard::ArrayData* a = column(c);
    if (a == nullptr) return Status::Ok();
    NAVI_ASSIGN_OR_RETURN(*view, AsStrings(*a, p));
    return Status::Ok();
  };
  auto rows = [&](ClipsColumn c, int width, std::optional<Float64Rows>* view) -> Status {
    const shard::ArrayData* a = column(c);
    if (a == nullptr) return Status::Ok();
    NAVI_ASSIGN_OR_RETURN(*view, AsRows(*a, width, p));
    return Status::Ok();
  };
  NAVI_RETURN_IF_ERROR(strings(ClipsColumn::kSceneToken, &out->scene_token));
  NAVI_RETURN_IF_ERROR(strings(ClipsColumn::kLocation, &out->location));
  NAVI_RETURN_IF_ERROR(rows(ClipsColumn::kEgoPoseWorld, kPoseWidth, &out->ego_pose_world));
  NAVI_RETURN_IF_ERROR(strings(ClipsColumn::kLidarPath, &out->lidar_path));
  NAVI_RETURN_IF_ERROR(rows(ClipsColumn::kKeyframeTimeS, kKeyframeTimeWidth, &out->keyframe_time_s));
  if (const shard::ArrayData* a = column(ClipsColumn::kImagePaths)) {
    NAVI_ASSIGN_OR_RETURN(out->image_paths, AsImagePaths(*a, p));
  }
  NAVI_RETURN_IF_ERROR(rows(ClipsColumn::kCamIntrinsic, kIntrinsicWidth, &out->cam_intrinsic));
  NAVI_RETURN_IF_ERROR(rows(ClipsColumn::kCamExtrinsic, kExtrinsicWidth, &out->cam_extrinsic));
  if (const shard::ArrayData* a = column(ClipsColumn::kAgents)) {
    NAVI_ASSIGN_OR_RETURN(out->agents, AsAgents(*a, p));
  }
  if (const shard::ArrayData* a = column(ClipsColumn::kKeyframeValid)) {
    auto v = shard::AsFlatFixedSizeList<uint8_t>(*a, kKeyframeTimeWidth);
    if (!v.ok()) return v.status().WithContext(p);
    out->keyframe_valid = KeyframeValidRows{v->values};
  }
  return Status::Ok();
}

int KeyframeValidRows::FutureHeld(int64_t i) const {
  int n = 0;
  while (n < kNumFuture && valid(i, kNumPast + n)) ++n;
  return n;
}

int KeyframeValidRows::PastHeld(int64_t i) const {
  int n = 0;
  while (n < kNumPast && valid(i, kNumPast - 1 - n)) ++n;
  return n;
}

Status ClipsReader::RefusePartial(const ClipsBatch& b) const {
  if (accept_partial_ || !b.keyframe_valid) return Status::Ok();
  for (int64_t i = 0; i < b.num_rows; ++i) {
    const int past = b.keyframe_valid->PastHeld(i), future = b.keyframe_valid->FutureHeld(i);
    if (past == kNumPast && future == kNumFuture) continue;
    return Status::InvalidData(
        "{}: row {} (token {}) holds {} of the {} past and {} of the {} future keyframes (a sample of nusc-slice "
        "--protocol keyframe); only eval-l2 scores such clips: slice with --protocol window for this tool",
        path(), b.first_row + i, b.token[i], past, kNumPast, future, kNumFuture);
  }
  return Status::Ok();
}

Status CheckWaypoints(const ClipsBatch& b, const Float64Rows& column, int64_t i) {
  const std::string_view token = b.token.IsValid(i) ? b.token[i] : std::string_view("<null>");
  const double* v = column.row(i);
  for (int k = 0; k < column.width; ++k) {
    const bool position = k % kValuesPerWaypoint != 2;
    if (std::isfinite(v[k]) && (!position || std::abs(v[k]) <= nusc::kMaxCoordinateM)) continue;
    return Status::InvalidData("clips row {} (token {}): {}[{}] = {} {}", b.first_row + i, token,
                               column.array->field->name, k, v[k],
                               std::isfinite(v[k]) ? fmt::format("lies beyond {} m of the ego", nusc::kMaxCoordinateM)
                                                   : std::string("is not a finite number"));
  }
  return Status::Ok();
}

Result<std::vector<std::string>> ClipsReader::ReadTokens() const {
  // No reserve(num_rows()): that sums what the batch headers claim, which a corrupt file can make
  // 2^40 (std::bad_alloc before any batch is checked against its buffers).
  std::vector<std::string> out;
  for (int b = 0; b < num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(ClipsBatch batch, ReadBatch(b));
    for (int64_t i = 0; i < batch.num_rows; ++i) out.emplace_back(batch.token[i]);
  }
  return out;
}

// ---- writing ----

Result<shard::ShardMetadata> ClipsWriter::Metadata(const std::string& producer) {
  NAVI_ASSIGN_OR_RETURN(const shard::DeclaredSchema* declared, Declared());
  return declared->BaseMetadata(producer);
}

Result<shard::Schema> ClipsWriter::MakeSchema(const ClipsWriterOptions& options, const shard::ShardMetadata& metadata) {
  NAVI_ASSIGN_OR_RETURN(const shard::DeclaredSchema* declared, Declared());
  shard::Schema schema = declared->ToSchema();
  for (int c = 0; c < kNumOptionalColumns; ++c) {
    const auto column = static_cast<ClipsColumn>(c);
    if (std::find(options.columns.begin(), options.columns.end(), column) == options.columns.end()) continue;
    const shard::DeclaredColumn* declared_column = declared->FindColumn(kOptionalNames[c]);
    NAVI_CHECK_MSG(declared_column != nullptr, std::string("schemas/clips.json does not declare ") + kOptionalNames[c]);
    schema.fields.push_back(OptionalField(*declared_column, column, options.image_paths_layout));
  }
  metadata.StampOnto(&schema);
  return schema;
}

Result<std::unique_ptr<ClipsWriter>> ClipsWriter::Open(const std::string& path, const ClipsWriterOptions& options,
                                                       shard::ShardMetadata metadata) {
  NAVI_ASSIGN_OR_RETURN(shard::Schema schema, MakeSchema(options, metadata));
  NAVI_ASSIGN_OR_RETURN(auto writer, shard::ShardWriter::Open(path, std::move(schema), options.writer));
  return std::unique_ptr<ClipsWriter>(new ClipsWriter(std::move(writer)));
}

ClipsWriter::ClipsWriter(std::unique_ptr<shard::ShardWriter> writer) : writer_(std::move(writer)) {
  const shard::Schema& schema = writer_->schema();
  for (int c = 0; c < kNumRequiredColumns; ++c) {
    required_[c] = &writer_->builder().column(schema.FieldIndex(kRequiredNames[c]));
  }
  for (int c = 0; c < kNumOptionalColumns; ++c) {
    const int i = schema.FieldIndex(kOptionalNames[c]);
    optional_[c] = i < 0 ? nullptr : &writer_->builder().column(i);
  }
}

Status ClipsWriter::Append(const ClipsRow& row) {
  NAVI_RETURN_IF_ERROR(AppendRequired(row));
  NAVI_RETURN_IF_ERROR(AppendOptional(row));
  return writer_->EndRows(1);
}

Status ClipsWriter::AppendRequired(const ClipsRow& row) {
  NAVI_CHECK(row.wp_past != nullptr && row.wp_future != nullptr && row.accel_mps2 != nullptr);
  NAVI_RETURN_IF_ERROR(CheckRequiredValues({row.wp_past, row.wp_future, row.speed_mps, row.accel_mps2, row.yaw_rate_rps},
                                      writer_->rows_written(), row.token));
  auto strings = [&](Required c) -> shard::StringBuilder& { return Column<shard::StringBuilder>(required_[c]); };
  auto doubles = [&](Required c) -> shard::NumericBuilder<double>& {
    return Column<shard::NumericBuilder<double>>(required_[c]);
  };
  auto lists = [&](Required c) -> shard::FixedSizeListBuilder& {
    return Column<shard::FixedSizeListBuilder>(required_[c]);
  };
  NAVI_RETURN_IF_ERROR(strings(kToken).Append(row.token));
  NAVI_RETURN_IF_ERROR(strings(kSceneName).Append(row.scene_name));
  Column<shard::NumericBuilder<int64_t>>(required_[kTimestamp]).Append(row.timestamp_us);
  lists(kWpPast).AppendValues(row.wp_past);
  lists(kWpFuture).AppendValues(row.wp_future);
  doubles(kSpeed).Append(row.speed_mps);
  lists(kAccel).AppendValues(row.accel_mps2);
  doubles(kYawRate).Append(row.yaw_rate_rps);
  return strings(kEgoStateSource).Append(row.ego_state_source);
}

Status ClipsWriter::AppendOptional(const ClipsRow& row) {
  auto has = [&](ClipsColumn c) { return optional_[Index(c)] != nullptr; };
  auto values = [&](ClipsColumn c, const double* v) {
    if (!has(c)) return;
    NAVI_CHECK_MSG(v != nullptr, std::string("ClipsRow has no ") + ClipsColumnName(c));
    Column<shard::FixedSizeListBuilder>(optional_[Index(c)]).AppendValues(v);
  };
  auto string = [&](ClipsColumn c, std::optional<std::string_view> v) -> Status {
    if (!has(c)) return Status::Ok();
    auto& s = Column<shard::StringBuilder>(optional_[Index(c)]);
    if (!v) {
      s.AppendNull();
      return Status::Ok();
    }
    return s.Append(*v);
  };
  NAVI_RETURN_IF_ERROR(string(ClipsColumn::kSceneToken, row.scene_token));
  NAVI_RETURN_IF_ERROR(string(ClipsColumn::kLocation, row.location));
  values(ClipsColumn::kEgoPoseWorld, row.ego_pose_world);
  NAVI_RETURN_IF_ERROR(string(ClipsColumn::kLidarPath, row.lidar_path));
  values(ClipsColumn::kKeyframeTimeS, row.keyframe_time_s);
  if (has(ClipsColumn::kImagePaths)) NAVI_RETURN_IF_ERROR(AppendImagePaths(row.image_paths));
  values(ClipsColumn::kCamIntrinsic, row.cam_intrinsic);
  values(ClipsColumn::kCamExtrinsic, row.cam_extrinsic);
  if (has(ClipsColumn::kAgents)) NAVI_RETURN_IF_ERROR(AppendAgents(row.agents));
  if (has(ClipsColumn::kKeyframeValid)) {
    NAVI_CHECK_MSG(row.keyframe_valid != nullptr, "ClipsRow has no keyframe_valid");
    Column<shard::FixedSizeListBuilder>(optional_[Index(ClipsColumn::kKeyframeValid)]).AppendValues(row.keyframe_valid);
  }
  return Status::Ok();
}

Status ClipsWriter::AppendImagePaths(std::span<const std::optional<std::string_view>> paths) {
  shard::ArrayBuilder& column = *optional_[Index(ClipsColumn::kImagePaths)];
  shard::StringBuilder* items = nullptr;
  if (auto* fixed = dynamic_cast<shard::FixedSizeListBuilder*>(&column)) {
    NAVI_CHECK_MSG(paths.size() == static_cast<size_t>(kNumCameras), "image_paths: one entry per camera expected");
    fixed->Append();
    items = &fixed->child_as<shard::StringBuilder>();
  } else {
    auto& list = dynamic_cast<shard::ListBuilder&>(column);
    list.Append();
    items = &list.child_as<shard::StringBuilder>();
  }
  for (const std::optional<std::string_view>& p : paths) {
    if (!p) {
      items->AppendNull();
      continue;
    }
    NAVI_RETURN_IF_ERROR(items->Append(*p));
  }
  return Status::Ok();
}

namespace {

struct AgentBuilders {
  explicit AgentBuilders(shard::ListBuilder& list)
      : list(list),
        box(list.child_as<shard::StructBuilder>()),
        frame(box.child_as<shard::NumericBuilder<int8_t>>(kFrame)),
        instance(box.child_as<shard::StringBuilder>(kInstance)),
        category(box.child_as<shard::StringBuilder>(kCategory)),
        x(box.child_as<shard::NumericBuilder<double>>(kX)),
        y(box.child_as<shard::NumericBuilder<double>>(kY)),
        z(box.child_as<shard::NumericBuilder<double>>(kZ)),
        width(box.child_as<shard::NumericBuilder<double>>(kWidth)),
        length(box.child_as<shard::NumericBuilder<double>>(kLength)),
        height(box.child_as<shard::NumericBuilder<double>>(kHeight)),
        yaw(box.child_as<shard::NumericBuilder<double>>(kYaw)),
        visibility(box.child_as<shard::NumericBuilder<int8_t>>(kVisibility)) {}
  shard::ListBuilder& list;
  shard::StructBuilder& box;
  shard::NumericBuilder<int8_t>& frame;
  shard::StringBuilder& instance;
  shard::StringBuilder& category;
  shard::NumericBuilder<double>& x;
  shard::NumericBuilder<double>& y;
  shard::NumericBuilder<double>& z;
  shard::NumericBuilder<double>& width;
  shard::NumericBuilder<double>& length;
  shard::NumericBuilder<double>& height;
  shard::NumericBuilder<double>& yaw;
  shard::NumericBuilder<int8_t>& visibility;
};

}  // namespace

Status ClipsWriter::AppendAgents(std::span<const ClipsAgent> agents) {
  AgentBuilders b(Column<shard::ListBuilder>(optional_[Index(ClipsColumn::kAgents)]));
  b.list.Append();
  for (const ClipsAgent& a : agents) {
    b.box.Append();
    b.frame.Append(a.frame);
    NAVI_RETURN_IF_ERROR(b.instance.Append(a.instance_token));
    NAVI_RETURN_IF_ERROR(b.category.Append(a.category));
    b.x.Append(a.x);
    b.y.Append(a.y);
    b.z.Append(a.z);
    b.width.Append(a.width);
    b.length.Append(a.length);
    b.height.Append(a.height);
    b.yaw.Append(a.yaw);
    b.visibility.Append(a.visibility);
  }
  return Status::Ok();
}

Status ClipsWriter::ReserveAgents(int64_t boxes, int64_t instance_bytes, int64_t category_bytes) {
  if (optional_[Index(ClipsColumn::kAgents)] == nullptr) return Status::Ok();
  // Strings stay under the 2 GiB a batch can hold, or the appends would fail.
  constexpr int64_t kMaxBytes = int64_t{1} << 31;
  if (boxes <= 0 || instance_bytes >= kMaxBytes || category_bytes >= kMaxBytes) return Status::Ok();
  AgentBuilders b(Column<shard::ListBuilder>(optional_[Index(ClipsColumn::kAgents)]));
  // One bulk append of zeros gives each buffer its capacity; Reset() empties them and keeps it.
  const std::vector<char> zeros(static_cast<size_t>(std::max({boxes * 8, instance_bytes, category_bytes})));
  b.frame.AppendValues(reinterpret_cast<const int8_t*>(zeros.data()), boxes);
  b.visibility.AppendValues(reinterpret_cast<const int8_t*>(zeros.data()), boxes);
  for (auto* d : {&b.x, &b.y, &b.z, &b.width, &b.length, &b.height, &b.yaw}) {
    d->AppendValues(reinterpret_cast<const double*>(zeros.data()), boxes);
  }
  for (auto [s, bytes] : {std::pair{&b.instance, instance_bytes}, std::pair{&b.category, category_bytes}}) {
    NAVI_RETURN_IF_ERROR(s->Append(std::string_view(zeros.data(), static_cast<size_t>(bytes))));
    for (int64_t i = 1; i < boxes; ++i) NAVI_RETURN_IF_ERROR(s->Append({}));
  }
  b.list.Reset();
  return Status::Ok();
}

}  // namespace navidrive::clip
