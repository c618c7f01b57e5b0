#include "shard/builder.h"

#include <limits>

namespace navidrive::shard {

void ArrayBuilder::AppendValidity(bool valid) {
  if (!valid && validity_.empty()) {
    // First null: materialize the bitmap with all earlier slots valid.
    validity_.assign(static_cast<size_t>((length_ + 8) / 8), 0);
    for (int64_t i = 0; i < length_; ++i) validity_[i >> 3] |= static_cast<uint8_t>(1u << (i & 7));
  }
  if (!validity_.empty()) {
    if (static_cast<int64_t>(validity_.size()) * 8 <= length_) validity_.push_back(0);
    if (valid) validity_[length_ >> 3] |= static_cast<uint8_t>(1u << (length_ & 7));
  }
  if (!valid) ++null_count_;
  ++length_;
}

void ArrayBuilder::Reset() {
  length_ = 0;
  null_count_ = 0;
  validity_.clear();
}

ArrayData ArrayBuilder::FinishCommon() {
  ArrayData a;
  a.field = field_;
  a.length = length_;
  a.null_count = null_count_;
  if (null_count_ > 0) a.validity = {validity_.data(), static_cast<int64_t>((length_ + 7) / 8)};
  return a;
}

void BoolBuilder::Append(bool value) {
  if (static_cast<int64_t>(bits_.size()) * 8 <= length_) bits_.push_back(0);
  if (value) bits_[length_ >> 3] |= static_cast<uint8_t>(1u << (length_ & 7));
  AppendValidity(true);
}

void BoolBuilder::AppendNull() {
  if (static_cast<int64_t>(bits_.size()) * 8 <= length_) bits_.push_back(0);
  AppendValidity(false);
}

void BoolBuilder::Reset() {
  ArrayBuilder::Reset();
  bits_.clear();
}

ArrayData BoolBuilder::Finish() {
  ArrayData a = FinishCommon();
  a.values = {bits_.data(), static_cast<int64_t>((length_ + 7) / 8)};
  return a;
}

Status StringBuilder::Append(std::string_view value) {
  if (data_.size() + value.size() > static_cast<size_t>(std::numeric_limits<int32_t>::max())) {
    return Status::OutOfRange("column '{}': string data of one batch would pass 2 GiB; lower the batch rows",
                              field_->name);
  }
  data_.insert(data_.end(), value.begin(), value.end());
  offsets_.push_back(static_cast<int32_t>(data_.size()));
  AppendValidity(true);
  return Status::Ok();
}

void StringBuilder::AppendNull() {
  offsets_.push_back(static_cast<int32_t>(data_.size()));
  AppendValidity(false);
}

void StringBuilder::Reset() {
  ArrayBuilder::Reset();
  offsets_.assign(1, 0);
  data_.clear();
}

ArrayData StringBuilder::Finish() {
  ArrayData a = FinishCommon();
  a.values = {reinterpret_cast<const uint8_t*>(offsets_.data()), static_cast<int64_t>(offsets_.size() * 4)};
  a.data = {reinterpret_cast<const uint8_t*>(data_.data()), static_cast<int64_t>(data_.size())};
  return a;
}

ListBuilder::ListBuilder(const Field* field) : ArrayBuilder(field), child_(MakeBuilder(&field->type.item())) {
  offsets_.push_back(0);
}

void ListBuilder::Append() {
  // The offset that ends the previous list is the current child length; the last one is
  // written at Finish().
  offsets_.back() = static_cast<int32_t>(child_->length());
  offsets_.push_back(static_cast<int32_t>(child_->length()));
  AppendValidity(true);
}

void ListBuilder::AppendNull() {
  offsets_.back() = static_cast<int32_t>(child_->length());
  offsets_.push_back(static_cast<int32_t>(child_->length()));
  AppendValidity(false);
}

void ListBuilder::Reset() {
  ArrayBuilder::Reset();
  offsets_.assign(1, 0);
  child_->Reset();
}

ArrayData ListBuilder::Finish() {
  offsets_.back() = static_cast<int32_t>(child_->length());
  ArrayData a = FinishCommon();
  a.values = {reinterpret_cast<const uint8_t*>(offsets_.data()), static_cast<int64_t>(offsets_.size() * 4)};
  a.children.push_back(child_->Finish());
  return a;
}

Status ListBuilder::Validate() const {
  if (child_->length() > std::numeric_limits<int32_t>::max()) {
    return Status::OutOfRange("column '{}': more than 2^31 list items in one batch", field_->name);
  }
  return child_->Validate();
}

FixedSizeListBuilder::FixedSizeListBuilder(const Field* field)
    : ArrayBuilder(field), child_(MakeBuilder(&field->type.item())) {}

void FixedSizeListBuilder::Append() { AppendValidity(true); }

void FixedSizeListBuilder::AppendNull() {
  for (int32_t i = 0; i < list_size(); ++i) child_->AppendNull();
  AppendValidity(false);
}

void FixedSizeListBuilder::Reset() {
  ArrayBuilder::Reset();
  child_->Reset();
}

ArrayData FixedSizeListBuilder::Finish() {
  ArrayData a = FinishCommon();
  a.children.push_back(child_->Finish());
  return a;
}

Status FixedSizeListBuilder::Validate() const {
  if (child_->length() != length_ * list_size()) {
    return Status::Internal("column '{}': {} rows of {} items need {} items, builder has {}", field_->name, length_,
                            list_size(), length_ * list_size(), child_->length());
  }
  return child_->Validate();
}

StructBuilder::StructBuilder(const Field* field) : ArrayBuilder(field) {
  for (const Field& f : field->type.children) children_.push_back(MakeBuilder(&f));
}

void StructBuilder::Append() { AppendValidity(true); }

void StructBuilder::AppendNull() {
  for (auto& c : children_) c->AppendNull();
  AppendValidity(false);
}

void StructBuilder::Reset() {
  ArrayBuilder::Reset();
  for (auto& c : children_) c->Reset();
}

ArrayData StructBuilder::Finish() {
  ArrayData a = FinishCommon();
  for (auto& c : children_) a.children.push_back(c->Finish());
  return a;
}

Status StructBuilder::Validate() const {
  for (const auto& c : children_) {
    if (c->length() != length_) {
      return Status::Internal("column '{}': struct has {} rows but child '{}' has {}", field_->name, length_,
                              c->field().name, c->length());
    }
    NAVI_RETURN_IF_ERROR(c->Validate());
  }
  return Status::Ok();
}

std::unique_ptr<ArrayBuilder> MakeBuilder(const Field* field) {
  switch (field->type.id) {
    case TypeId::kBool: return std::make_unique<BoolBuilder>(field);
    case TypeId::kInt8: return std::make_unique<NumericBuilder<int8_t>>(field);
    case TypeId::kInt16: return std::make_unique<NumericBuilder<int16_t>>(field);
    case TypeId::kInt32: return std::make_unique<NumericBuilder<int32_t>>(field);
    case TypeId::kInt64: return std::make_unique<NumericBuilder<int64_t>>(field);
    case TypeId::kUInt8: return std::make_unique<NumericBuilder<uint8_t>>(field);
    case TypeId::kUInt16: return std::make_unique<NumericBuilder<uint16_t>>(field);
    case TypeId::kUInt32: return std::make_unique<NumericBuilder<uint32_t>>(field);
    case TypeId::kUInt64: return std::make_unique<NumericBuilder<uint64_t>>(field);
    case TypeId::kFloat32: return std::make_unique<NumericBuilder<float>>(field);
    case TypeId::kFloat64: return std::make_unique<NumericBuilder<double>>(field);
    case TypeId::kUtf8:
    case TypeId::kBinary: return std::make_unique<StringBuilder>(field);
    case TypeId::kList: return std::make_unique<ListBuilder>(field);
    case TypeId::kFixedSizeList: return std::make_unique<FixedSizeListBuilder>(field);
    case TypeId::kStruct: return std::make_unique<StructBuilder>(field);
  }
  NAVI_CHECK_MSG(false, "unknown type id");
  return nullptr;
}

namespace {
template <typename T>
void AppendNumericSlice(const ArrayData& src, int64_t begin, int64_t end, ArrayBuilder* dst) {
  auto* b = static_cast<NumericBuilder<T>*>(dst);
  const T* v = reinterpret_cast<const T*>(src.values.data);
  if (src.null_count == 0) {
    b->AppendValues(v + begin, end - begin);
    return;
  }
  for (int64_t i = begin; i < end; ++i) {
    if (src.IsValid(i)) {
      b->Append(v[i]);
    } else {
      b->AppendNull();
    }
  }
}

void AppendBoolSlice(const ArrayData& src, int64_t begin, int64_t end, BoolBuilder* b) {
  for (int64_t i = begin; i < end; ++i) {
    if (src.IsValid(i)) {
      b->Append(BitIsSet(src.values.data, i));
    } else {
      b->AppendNull();
    }
  }
}

Status AppendStringSlice(const ArrayData& src, int64_t begin, int64_t end, StringBuilder* b) {
  const auto* o = reinterpret_cast<const int32_t*>(src.values.data);
  const auto* d = reinterpret_cast<const char*>(src.data.data);
  for (int64_t i = begin; i < end; ++i) {
    if (src.IsValid(i)) {
      NAVI_RETURN_IF_ERROR(b->Append(std::string_view(d + o[i], static_cast<size_t>(o[i + 1] - o[i]))));
    } else {
      b->AppendNull();
    }
  }
  return Status::Ok();
}

Status AppendListSlice(const ArrayData& src, int64_t begin, int64_t end, ListBuilder* b) {
  const auto* o = reinterpret_cast<const int32_t*>(src.values.data);
  for (int64_t i = begin; i < end; ++i) {
    if (src.IsValid(i)) {
      b->Append();
      NAVI_RETURN_IF_ERROR(AppendSlice(src.children[0], o[i], o[i + 1], &b->child()));
    } else {
      b->AppendNull();
    }
  }
  return Status::Ok();
}

// Without nulls the items of all rows are one contiguous run of the child.
Status AppendFixedSizeListSlice(const ArrayData& src, int64_t begin, int64_t end, FixedSizeListBuilder* b) {
  const int64_t n = src.type().list_size;
  if (src.null_count == 0) {
    for (int64_t i = begin; i < end; ++i) b->Append();
    return AppendSlice(src.children[0], begin * n, end * n, &b->child());
  }
  for (int64_t i = begin; i < end; ++i) {
    if (src.IsValid(i)) {
      b->Append();
      NAVI_RETURN_IF_ERROR(AppendSlice(src.children[0], i * n, (i + 1) * n, &b->child()));
    } else {
      b->AppendNull();
    }
  }
  return Status::Ok();
}

Status AppendStructSlice(const ArrayData& src, int64_t begin, int64_t end, StructBuilder* b) {
  if (src.null_count == 0) {
    for (int64_t i = begin; i < end; ++i) b->Append();
    for (int c = 0; c < b->num_children(); ++c) {
      NAVI_RETURN_IF_ERROR(AppendSlice(src.children[c], begin, end, &b->child(c)));
    }
    return Status::Ok();
  }
  for (int64_t i = begin; i < end; ++i) {
    if (src.IsValid(i)) {
      b->Append();
      for (int c = 0; c < b->num_children(); ++c) {
        NAVI_RETURN_IF_ERROR(AppendSlice(src.children[c], i, i + 1, &b->child(c)));
      }
    } else {
      b->AppendNull();  // placeholder children
    }
  }
  return Status::Ok();
}
}  // namespace

Status AppendSlice(const ArrayData& src, int64_t begin, int64_t end, ArrayBuilder* dst) {
  const DataType& t = src.type();
  if (!t.Equals(dst->field().type)) {
    return Status::InvalidData("column '{}': cannot append {} values to a {} column", dst->field().name,
                               t.ToString(), dst->field().type.ToString());
  }
  switch (t.id) {
    case TypeId::kBool: AppendBoolSlice(src, begin, end, static_cast<BoolBuilder*>(dst)); return Status::Ok();
    case TypeId::kInt8: AppendNumericSlice<int8_t>(src, begin, end, dst); return Status::Ok();
    case TypeId::kInt16: AppendNumericSlice<int16_t>(src, begin, end, dst); return Status::Ok();
    case TypeId::kInt32: AppendNumericSlice<int32_t>(src, begin, end, dst); return Status::Ok();
    case TypeId::kInt64: AppendNumericSlice<int64_t>(src, begin, end, dst); return Status::Ok();
    case TypeId::kUInt8: AppendNumericSlice<uint8_t>(src, begin, end, dst); return Status::Ok();
    case TypeId::kUInt16: AppendNumericSlice<uint16_t>(src, begin, end, dst); return Status::Ok();
    case TypeId::kUInt32: AppendNumericSlice<uint32_t>(src, begin, end, dst); return Status::Ok();
    case TypeId::kUInt64: AppendNumericSlice<uint64_t>(src, begin, end, dst); return Status::Ok();
    case TypeId::kFloat32: AppendNumericSlice<float>(src, begin, end, dst); return Status::Ok();
    case TypeId::kFloat64: AppendNumericSlice<double>(src, begin, end, dst); return Status::Ok();
    case TypeId::kUtf8:
    case TypeId::kBinary: return AppendStringSlice(src, begin, end, static_cast<StringBuilder*>(dst));
    case TypeId::kList: return AppendListSlice(src, begin, end, static_cast<ListBuilder*>(dst));
    case TypeId::kFixedSizeList:
      return AppendFixedSizeListSlice(src, begin, end, static_cast<FixedSizeListBuilder*>(dst));
    case TypeId::kStruct: return AppendStructSlice(src, begin, end, static_cast<StructBuilder*>(dst));
  }
  return Status::Internal("unknown type");
}

RecordBatchBuilder::RecordBatchBuilder(const Schema* schema) : schema_(schema) {
  for (const Field& f : schema->fields) columns_.push_back(MakeBuilder(&f));
}

Status RecordBatchBuilder::Validate() const {
  for (const auto& c : columns_) {
    if (c->length() != num_rows()) {
      return Status::Internal("column '{}' has {} rows, column '{}' has {}", c->field().name, c->length(),
                              columns_[0]->field().name, num_rows());
    }
    NAVI_RETURN_IF_ERROR(c->Validate());
  }
  return Status::Ok();
}

std::vector<ArrayData> RecordBatchBuilder::Finish() {
  std::vector<ArrayData> out;
  out.reserve(columns_.size());
  for (auto& c : columns_) out.push_back(c->Finish());
  return out;
}

void RecordBatchBuilder::Reset() {
  for (auto& c : columns_) c->Reset();
}

}  // namespace navidrive::shard
