#include "clip/predictions_shard.h"

#include <limits>

#include "shard/metadata.h"
#include "util/logging.h"

namespace navidrive::clip {
namespace {

using shard::ArrayData;
using shard::TypeId;

Result<FloatValues> AsFloat(const ArrayData& a, const std::string& what) {
  FloatValues c;
  c.array = &a;
  if (a.type().id == TypeId::kFloat64) {
    c.f64 = reinterpret_cast<const double*>(a.values.data);
  } else if (a.type().id == TypeId::kFloat32) {
    c.f32 = reinterpret_cast<const float*>(a.values.data);
  } else {
    return Status::InvalidData("{}: values are {}, expected float32 or float64", what, a.type().ToString());
  }
  return c;
}

Result<CandidateLists> AsCandidateLists(const ArrayData& column, const std::string& path) {
  CandidateLists l;
  NAVI_ASSIGN_OR_RETURN(l.outer, shard::AsList(column));
  l.candidates = l.outer.child;
  const ArrayData* values = nullptr;
  if (l.candidates->type().id == TypeId::kFixedSizeList) {
    NAVI_ASSIGN_OR_RETURN(auto v, shard::AsFixedSizeList(*l.candidates));
    l.fixed_size = v.list_size;
    values = v.child;
  } else {
    NAVI_ASSIGN_OR_RETURN(auto v, shard::AsList(*l.candidates));
    l.inner_offsets = v.offsets;
    values = v.child;
  }
  NAVI_ASSIGN_OR_RETURN(l.values, AsFloat(*values, path + ": waypoints"));
  return l;
}

Status CheckSchema(const shard::Schema& schema, const std::string& path, int c_token, int c_wp) {
  if (auto kind = schema.GetMetadata(shard::kMetaSchema); kind && *kind != "predictions") {
    log::Warn("{}: schema metadata says '{}', reading it as predictions", path, *kind);
  }
  if (!schema.fields[c_token].type.is_binary_like()) {
    return Status::InvalidData("{}: column 'token' is {}, expected utf8", path, schema.fields[c_token].type.ToString());
  }
  const shard::DataType& wp_type = schema.fields[c_wp].type;
  if (wp_type.id != TypeId::kList ||
      (wp_type.item().type.id != TypeId::kFixedSizeList && wp_type.item().type.id != TypeId::kList)) {
    return Status::InvalidData("{}: column 'waypoints' is {}, expected list<fixed_size_list<float64, 24>>", path,
                               wp_type.ToString());
  }
  return Status::Ok();
}

}  // namespace

double FloatValues::operator[](int64_t i) const {
  if (!array->IsValid(i)) return std::numeric_limits<double>::quiet_NaN();
  return f64 ? f64[i] : static_cast<double>(f32[i]);
}

Result<std::unique_ptr<PredictionsReader>> PredictionsReader::Open(const std::string& path) {
  std::unique_ptr<PredictionsReader> r(new PredictionsReader());
  shard::ReaderOptions options;
  options.check_utf8 = true;  // tokens a stage copies into its output
  NAVI_ASSIGN_OR_RETURN(r->shard_, shard::ShardReader::Open(path, options));
  NAVI_ASSIGN_OR_RETURN(r->token_, r->shard_->ColumnIndex("token"));
  // A shard of another kind (clips, commands) given as predictions: say what it is.
  const auto kind = r->shard_->schema().GetMetadata(shard::kMetaSchema);
  if (kind && *kind != "predictions" && r->shard_->schema().FieldIndex("waypoints") < 0) {
    return Status::InvalidData("{}: is a {} shard, not a predictions shard (no column 'waypoints')", path, *kind);
  }
  NAVI_ASSIGN_OR_RETURN(r->waypoints_, r->shard_->ColumnIndex("waypoints"));
  NAVI_RETURN_IF_ERROR(CheckSchema(r->shard_->schema(), path, r->token_, r->waypoints_));
  return r;
}

Result<PredictionsBatch> PredictionsReader::ReadBatch(int b) const {
  PredictionsBatch out;
  NAVI_ASSIGN_OR_RETURN(out.batch, shard_->ReadBatch(b));
  out.num_rows = out.batch.num_rows;
  NAVI_ASSIGN_OR_RETURN(out.token, shard::AsString(out.batch.column(token_)));
  NAVI_ASSIGN_OR_RETURN(out.waypoints, AsCandidateLists(out.batch.column(waypoints_), path()));
  return out;
}

Result<std::vector<std::optional<std::string>>> PredictionsReader::ReadTokens() const {
  return shard::ReadStringColumn(*shard_, "token");
}

}  // namespace navidrive::clip
