// Arrays as the reader hands them out: zero-copy views into the mapped file (or into buffers
// the reader decompressed), in Arrow's physical layout. An ArrayData and every view made from it
// borrow memory: they are valid while the RecordBatch that holds them (and its reader) lives.
#pragma once

#include <cstdint>
#include <cstring>
#include <string_view>
#include <vector>

#include "shard/types.h"
#include "util/status.h"

namespace navidrive::shard {

struct BufferView {
  const uint8_t* data = nullptr;
  int64_t size = 0;
};

inline bool BitIsSet(const uint8_t* bits, int64_t i) { return (bits[i >> 3] >> (i & 7)) & 1; }

struct ArrayData {
  const Field* field = nullptr;  // owned by the schema of the reader or writer
  int64_t length = 0;
  int64_t null_count = 0;
  // Arrow buffers by layout: validity (all types); values (primitive) or offsets (utf8, binary,
  // list); data (utf8, binary). Validity may be empty when null_count == 0.
  BufferView validity;
  BufferView values;
  BufferView data;
  std::vector<ArrayData> children;

  const DataType& type() const { return field->type; }
  bool IsValid(int64_t i) const { return validity.data == nullptr || BitIsSet(validity.data, i); }
  bool IsNull(int64_t i) const { return !IsValid(i); }
};

// Typed, zero-copy views. Make them with the As* functions below, which check the type.
template <typename T>
struct NumericView {
  const ArrayData* array = nullptr;
  const T* values = nullptr;
  int64_t length = 0;
  T operator[](int64_t i) const { return values[i]; }
  bool IsValid(int64_t i) const { return array->IsValid(i); }
};

struct BoolView {
  const ArrayData* array = nullptr;
  int64_t length = 0;
  bool operator[](int64_t i) const { return BitIsSet(array->values.data, i); }
  bool IsValid(int64_t i) const { return array->IsValid(i); }
};

struct StringView {  // utf8 and binary
  const ArrayData* array = nullptr;
  const int32_t* offsets = nullptr;
  const char* data = nullptr;
  int64_t length = 0;
  std::string_view operator[](int64_t i) const {
    return {data + offsets[i], static_cast<size_t>(offsets[i + 1] - offsets[i])};
  }
  bool IsValid(int64_t i) const { return array->IsValid(i); }
};

struct ListView {
  const ArrayData* array = nullptr;
  const int32_t* offsets = nullptr;
  const ArrayData* child = nullptr;
  int64_t length = 0;
  int64_t begin(int64_t i) const { return offsets[i]; }
  int64_t end(int64_t i) const { return offsets[i + 1]; }
  int64_t size(int64_t i) const { return offsets[i + 1] - offsets[i]; }
  bool IsValid(int64_t i) const { return array->IsValid(i); }
};

struct FixedSizeListView {
  const ArrayData* array = nullptr;
  const ArrayData* child = nullptr;
  int32_t list_size = 0;
  int64_t length = 0;
  int64_t begin(int64_t i) const { return i * list_size; }
  bool IsValid(int64_t i) const { return array->IsValid(i); }
};

Status TypeMismatch(const ArrayData& array, const char* wanted);

template <typename T>
Result<NumericView<T>> AsNumeric(const ArrayData& array) {
  if (array.type().id != TypeTraits<T>::kId) return TypeMismatch(array, TypeIdName(TypeTraits<T>::kId));
  NumericView<T> v;
  v.array = &array;
  v.values = reinterpret_cast<const T*>(array.values.data);
  v.length = array.length;
  return v;
}
Result<BoolView> AsBool(const ArrayData& array);
Result<StringView> AsString(const ArrayData& array);  // utf8 or binary
Result<ListView> AsList(const ArrayData& array);
Result<FixedSizeListView> AsFixedSizeList(const ArrayData& array);

// A fixed_size_list<T, n> column (n values per row, row-major) as one flat span of T — the usual
// way stages read waypoints. Fails unless the child is T and has no nulls.
template <typename T>
Result<NumericView<T>> AsFlatFixedSizeList(const ArrayData& array, int32_t expected_list_size) {
  NAVI_ASSIGN_OR_RETURN(FixedSizeListView list, AsFixedSizeList(array));
  if (list.list_size != expected_list_size) {
    return Status::InvalidData("column '{}' has {} values per row, expected {}", array.field->name, list.list_size,
                               expected_list_size);
  }
  if (list.child->null_count != 0) {
    return Status::InvalidData("column '{}' has {} null items", array.field->name, list.child->null_count);
  }
  return AsNumeric<T>(*list.child);
}

}  // namespace navidrive::shard
