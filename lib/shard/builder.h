// Column builders: append values row by row (or in bulk), then hand the writer a batch of
// ArrayData views into the builders' memory. A RecordBatchBuilder holds one builder per column,
// made from the schema; after a batch is written, Reset() empties them and keeps their capacity,
// so a streaming writer's memory stays bounded by one batch.
#pragma once

#include <memory>
#include <string_view>
#include <vector>

#include "shard/array.h"
#include "shard/types.h"

namespace navidrive::shard {

class ArrayBuilder {
 public:
  explicit ArrayBuilder(const Field* field) : field_(field) {}
  virtual ~ArrayBuilder() = default;
  ArrayBuilder(const ArrayBuilder&) = delete;
  ArrayBuilder& operator=(const ArrayBuilder&) = delete;

  const Field& field() const { return *field_; }
  int64_t length() const { return length_; }
  int64_t null_count() const { return null_count_; }

  // Appends a null slot (fixed_size_list and struct builders also append placeholder children).
  virtual void AppendNull() = 0;
  virtual void Reset();
  // Views into this builder's memory, valid until the next append or Reset().
  virtual ArrayData Finish() = 0;
  // Checks that children have the lengths the parent implies; names the column when not.
  virtual Status Validate() const { return Status::Ok(); }

 protected:
  void AppendValidity(bool valid);
  ArrayData FinishCommon();

  const Field* field_;
  int64_t length_ = 0;
  int64_t null_count_ = 0;
  std::vector<uint8_t> validity_;  // materialized only once the first null arrives
};

template <typename T>
class NumericBuilder final : public ArrayBuilder {
 public:
  using ArrayBuilder::ArrayBuilder;
  void Append(T value) {
    values_.push_back(value);
    AppendValidity(true);
  }
  void AppendValues(const T* values, int64_t n) {
    values_.insert(values_.end(), values, values + n);
    if (!validity_.empty()) {
      for (int64_t i = 0; i < n; ++i) AppendValidity(true);
    } else {
      length_ += n;
    }
  }
  void AppendNull() override {
    values_.push_back(T{});
    AppendValidity(false);
  }
  void Reset() override {
    ArrayBuilder::Reset();
    values_.clear();
  }
  ArrayData Finish() override {
    ArrayData a = FinishCommon();
    a.values = {reinterpret_cast<const uint8_t*>(values_.data()), static_cast<int64_t>(values_.size() * sizeof(T))};
    return a;
  }

 private:
  std::vector<T> values_;
};

class BoolBuilder final : public ArrayBuilder {
 public:
  using ArrayBuilder::ArrayBuilder;
  void Append(bool value);
  void AppendNull() override;
  void Reset() override;
  ArrayData Finish() override;

 private:
  std::vector<uint8_t> bits_;
};

// utf8 and binary.
class StringBuilder final : public ArrayBuilder {
 public:
  explicit StringBuilder(const Field* field) : ArrayBuilder(field) { offsets_.push_back(0); }
  // Fails (and appends nothing) when the column's character data would pass 2 GiB, the limit of
  // Arrow's 32-bit offsets; the writer flushes batches long before that.
  Status Append(std::string_view value);
  void AppendNull() override;
  void Reset() override;
  ArrayData Finish() override;
  int64_t data_bytes() const { return static_cast<int64_t>(data_.size()); }

 private:
  std::vector<int32_t> offsets_;
  std::vector<char> data_;
};

class ListBuilder final : public ArrayBuilder {
 public:
  explicit ListBuilder(const Field* field);
  ArrayBuilder& child() { return *child_; }
  template <typename B>
  B& child_as() {
    auto* b = dynamic_cast<B*>(child_.get());
    NAVI_CHECK_MSG(b != nullptr, "list item builder of '" + field_->name + "' is not the requested type");
    return *b;
  }
  // Starts a list: append its items to child() afterwards.
  void Append();
  void AppendNull() override;
  void Reset() override;
  ArrayData Finish() override;
  Status Validate() const override;

 private:
  std::vector<int32_t> offsets_;
  std::unique_ptr<ArrayBuilder> child_;
};

class FixedSizeListBuilder final : public ArrayBuilder {
 public:
  explicit FixedSizeListBuilder(const Field* field);
  ArrayBuilder& child() { return *child_; }
  template <typename B>
  B& child_as() {
    auto* b = dynamic_cast<B*>(child_.get());
    NAVI_CHECK_MSG(b != nullptr, "fixed_size_list item builder of '" + field_->name + "' is not the requested type");
    return *b;
  }
  int32_t list_size() const { return field_->type.list_size; }
  // Marks a valid row: append exactly list_size() items to child() for it.
  void Append();
  // A valid row from list_size() numbers at once (the child must be NumericBuilder<T>).
  template <typename T>
  void AppendValues(const T* values) {
    Append();
    child_as<NumericBuilder<T>>().AppendValues(values, list_size());
  }
  void AppendNull() override;
  void Reset() override;
  ArrayData Finish() override;
  Status Validate() const override;

 private:
  std::unique_ptr<ArrayBuilder> child_;
};

class StructBuilder final : public ArrayBuilder {
 public:
  explicit StructBuilder(const Field* field);
  int num_children() const { return static_cast<int>(children_.size()); }
  ArrayBuilder& child(int i) { return *children_.at(i); }
  template <typename B>
  B& child_as(int i) {
    auto* b = dynamic_cast<B*>(children_.at(i).get());
    NAVI_CHECK_MSG(b != nullptr, "struct child builder of '" + field_->name + "' is not the requested type");
    return *b;
  }
  // Marks a valid row: append one value to every child for it.
  void Append();
  void AppendNull() override;
  void Reset() override;
  ArrayData Finish() override;
  Status Validate() const override;

 private:
  std::vector<std::unique_ptr<ArrayBuilder>> children_;
};

std::unique_ptr<ArrayBuilder> MakeBuilder(const Field* field);

// Appends rows [begin, end) of `src` to `dst` (same type), nested children included. This is how
// shards are merged and re-batched without knowing their schema.
Status AppendSlice(const ArrayData& src, int64_t begin, int64_t end, ArrayBuilder* dst);

class RecordBatchBuilder {
 public:
  // The schema must outlive the builder (the writer owns both).
  explicit RecordBatchBuilder(const Schema* schema);

  int num_columns() const { return static_cast<int>(columns_.size()); }
  ArrayBuilder& column(int i) { return *columns_.at(i); }
  // Typed access by name; a wrong name or type is a programming error (CHECK).
  template <typename B>
  B& column(std::string_view name) {
    const int i = schema_->FieldIndex(name);
    NAVI_CHECK_MSG(i >= 0, "no column named '" + std::string(name) + "'");
    auto* b = dynamic_cast<B*>(columns_[i].get());
    NAVI_CHECK_MSG(b != nullptr, "column '" + std::string(name) + "' builder is not the requested type");
    return *b;
  }
  int64_t num_rows() const { return columns_.empty() ? 0 : columns_[0]->length(); }
  // All columns have the same length and every nested child the length its parent implies.
  Status Validate() const;
  std::vector<ArrayData> Finish();
  void Reset();

 private:
  const Schema* schema_;
  std::vector<std::unique_ptr<ArrayBuilder>> columns_;
};

}  // namespace navidrive::shard
