#include "shard/fb_schema.h"

namespace navidrive::shard::internal {
namespace fb = arrowfb;

namespace {

flatbuffers::Offset<fb::Field> BuildField(flatbuffers::FlatBufferBuilder& fbb, const Field& field) {
  std::vector<flatbuffers::Offset<fb::Field>> children;
  for (const Field& c : field.type.children) children.push_back(BuildField(fbb, c));
  std::vector<flatbuffers::Offset<fb::KeyValue>> kvs;
  for (const auto& [k, v] : field.metadata) kvs.push_back(fb::CreateKeyValueDirect(fbb, k.c_str(), v.c_str()));

  fb::Type type_type = fb::Type::NONE;
  flatbuffers::Offset<void> type;
  const DataType& t = field.type;
  switch (t.id) {
    case TypeId::kBool:
      type_type = fb::Type::Bool;
      type = fb::CreateBool(fbb).Union();
      break;
    case TypeId::kInt8:
    case TypeId::kInt16:
    case TypeId::kInt32:
    case TypeId::kInt64:
    case TypeId::kUInt8:
    case TypeId::kUInt16:
    case TypeId::kUInt32:
    case TypeId::kUInt64: {
      const bool is_signed = t.id <= TypeId::kInt64;
      type_type = fb::Type::Int;
      type = fb::CreateInt(fbb, t.byte_width() * 8, is_signed).Union();
      break;
    }
    case TypeId::kFloat32:
    case TypeId::kFloat64:
      type_type = fb::Type::FloatingPoint;
      type = fb::CreateFloatingPoint(fbb, t.id == TypeId::kFloat32 ? fb::Precision::SINGLE : fb::Precision::DOUBLE)
                 .Union();
      break;
    case TypeId::kUtf8:
      type_type = fb::Type::Utf8;
      type = fb::CreateUtf8(fbb).Union();
      break;
    case TypeId::kBinary:
      type_type = fb::Type::Binary;
      type = fb::CreateBinary(fbb).Union();
      break;
    case TypeId::kList:
      type_type = fb::Type::List;
      type = fb::CreateList(fbb).Union();
      break;
    case TypeId::kFixedSizeList:
      type_type = fb::Type::FixedSizeList;
      type = fb::CreateFixedSizeList(fbb, t.list_size).Union();
      break;
    case TypeId::kStruct:
      type_type = fb::Type::Struct_;
      type = fb::CreateStruct_(fbb).Union();
      break;
  }
  return fb::CreateFieldDirect(fbb, field.name.c_str(), field.nullable, type_type, type, 0, &children,
                               kvs.empty() ? nullptr : &kvs);
}

Result<TypeId> ParseIntType(const fb::Int* i, const std::string& where, const std::string& path) {
  if (i == nullptr) return Status::InvalidData("{}: column '{}' has an Int type without parameters", where, path);
  static constexpr TypeId kSigned[] = {TypeId::kInt8, TypeId::kInt16, TypeId::kInt32, TypeId::kInt64};
  static constexpr TypeId kUnsigned[] = {TypeId::kUInt8, TypeId::kUInt16, TypeId::kUInt32, TypeId::kUInt64};
  int idx = -1;
  switch (i->bit_width()) {
    case 8: idx = 0; break;
    case 16: idx = 1; break;
    case 32: idx = 2; break;
    case 64: idx = 3; break;
    default: return Status::InvalidData("{}: column '{}' has an integer of {} bits", where, path, i->bit_width());
  }
  return i->is_signed() ? kSigned[idx] : kUnsigned[idx];
}

Result<TypeId> ParseFloatType(const fb::FloatingPoint* fp, const std::string& where, const std::string& path) {
  if (fp == nullptr) return Status::InvalidData("{}: column '{}' has a float type without parameters", where, path);
  if (fp->precision() == fb::Precision::SINGLE) return TypeId::kFloat32;
  if (fp->precision() == fb::Precision::DOUBLE) return TypeId::kFloat64;
  return Status::Unimplemented("{}: column '{}' is float16, which navidrive does not read", where, path);
}

// The Arrow type of `f` as the type navidrive presents, and the layout it has in the file.
Status ParseType(const fb::Field* f, const std::string& where, const std::string& path, DataType* t,
                 FieldLayout* layout) {
  switch (f->type_type()) {
    case fb::Type::Bool: t->id = TypeId::kBool; return Status::Ok();
    case fb::Type::Int: {
      NAVI_ASSIGN_OR_RETURN(t->id, ParseIntType(f->type_as_Int(), where, path));
      return Status::Ok();
    }
    case fb::Type::FloatingPoint: {
      NAVI_ASSIGN_OR_RETURN(t->id, ParseFloatType(f->type_as_FloatingPoint(), where, path));
      return Status::Ok();
    }
    case fb::Type::Utf8: t->id = TypeId::kUtf8; return Status::Ok();
    case fb::Type::Binary: t->id = TypeId::kBinary; return Status::Ok();
    case fb::Type::LargeUtf8: t->id = TypeId::kUtf8; layout->layout = Layout::kLarge; return Status::Ok();
    case fb::Type::LargeBinary: t->id = TypeId::kBinary; layout->layout = Layout::kLarge; return Status::Ok();
    case fb::Type::Utf8View: t->id = TypeId::kUtf8; layout->layout = Layout::kView; return Status::Ok();
    case fb::Type::BinaryView: t->id = TypeId::kBinary; layout->layout = Layout::kView; return Status::Ok();
    case fb::Type::List: t->id = TypeId::kList; return Status::Ok();
    case fb::Type::LargeList: t->id = TypeId::kList; layout->layout = Layout::kLarge; return Status::Ok();
    case fb::Type::FixedSizeList: {
      const fb::FixedSizeList* l = f->type_as_FixedSizeList();
      if (l == nullptr || l->list_size() < 0) {
        return Status::InvalidData("{}: column '{}' has an invalid fixed_size_list size", where, path);
      }
      t->id = TypeId::kFixedSizeList;
      t->list_size = l->list_size();
      return Status::Ok();
    }
    case fb::Type::Struct_: t->id = TypeId::kStruct; return Status::Ok();
    case fb::Type::NONE: return Status::InvalidData("{}: column '{}' has no type", where, path);
    default:
      return Status::Unimplemented("{}: column '{}' has Arrow type {}, which navidrive does not read", where, path,
                                   fb::EnumNameType(f->type_type()));
  }
}

// A dictionary-encoded field: its type is the dictionary's value type (read as utf8 or binary),
// the batches hold integer indices.
Status ParseDictionary(const fb::DictionaryEncoding* d, const DataType& values, const std::string& where,
                       const std::string& path, FieldLayout* layout) {
  if (!values.is_binary_like()) {
    return Status::Unimplemented("{}: column '{}' is a dictionary-encoded {}; navidrive reads dictionary-encoded "
                                 "utf8 and binary only",
                                 where, path, values.ToString());
  }
  layout->dictionary = true;
  layout->dictionary_id = d->id();
  layout->index_type = TypeId::kInt32;  // what the format says a missing index type means
  if (d->index_type() != nullptr) {
    NAVI_ASSIGN_OR_RETURN(layout->index_type, ParseIntType(d->index_type(), where, path + " (dictionary indices)"));
  }
  return Status::Ok();
}

Result<Field> ParseField(const fb::Field* f, const std::string& where, const std::string& parent, int depth,
                         FieldLayout* layout) {
  Field out;
  out.name = f->name() ? f->name()->str() : "";
  const std::string path = parent.empty() ? out.name : parent + "." + out.name;
  if (depth > kMaxNestingDepth) return Status::InvalidData("{}: column '{}' nests deeper than {}", where, path, kMaxNestingDepth);
  out.nullable = f->nullable();
  if (f->custom_metadata()) {
    for (const fb::KeyValue* kv : *f->custom_metadata()) {
      if (kv == nullptr) continue;
      out.metadata.emplace_back(kv->key() ? kv->key()->str() : "", kv->value() ? kv->value()->str() : "");
    }
  }
  DataType& t = out.type;
  NAVI_RETURN_IF_ERROR(ParseType(f, where, path, &t, layout));
  const auto* children = f->children();
  const size_t num_children = children ? children->size() : 0;
  const size_t want_children = t.id == TypeId::kList || t.id == TypeId::kFixedSizeList ? 1 : 0;
  if (t.id != TypeId::kStruct && num_children != want_children) {
    return Status::InvalidData("{}: column '{}' of type {} has {} child fields, expected {}", where, path,
                               fb::EnumNameType(f->type_type()), num_children, want_children);
  }
  for (size_t i = 0; i < num_children; ++i) {
    const fb::Field* c = children->Get(static_cast<flatbuffers::uoffset_t>(i));
    if (c == nullptr) return Status::InvalidData("{}: column '{}' has a missing child field", where, path);
    layout->children.emplace_back();
    NAVI_ASSIGN_OR_RETURN(Field child, ParseField(c, where, path, depth + 1, &layout->children.back()));
    t.children.push_back(std::move(child));
  }
  if (f->dictionary() != nullptr) NAVI_RETURN_IF_ERROR(ParseDictionary(f->dictionary(), t, where, path, layout));
  return out;
}

}  // namespace

flatbuffers::Offset<fb::Schema> BuildSchema(flatbuffers::FlatBufferBuilder& fbb, const Schema& schema) {
  std::vector<flatbuffers::Offset<fb::Field>> fields;
  for (const Field& f : schema.fields) fields.push_back(BuildField(fbb, f));
  std::vector<flatbuffers::Offset<fb::KeyValue>> kvs;
  for (const auto& [k, v] : schema.metadata) kvs.push_back(fb::CreateKeyValueDirect(fbb, k.c_str(), v.c_str()));
  return fb::CreateSchemaDirect(fbb, fb::Endianness::Little, &fields, kvs.empty() ? nullptr : &kvs, nullptr);
}

Result<Schema> ParseSchema(const fb::Schema* fbs, const std::string& where, std::vector<FieldLayout>* layouts) {
  if (fbs == nullptr) return Status::InvalidData("{}: no schema", where);
  if (fbs->endianness() != fb::Endianness::Little) {
    return Status::Unimplemented("{}: big-endian Arrow data is not supported", where);
  }
  Schema schema;
  layouts->clear();
  if (fbs->fields()) {
    for (const fb::Field* f : *fbs->fields()) {
      if (f == nullptr) return Status::InvalidData("{}: schema has a missing field", where);
      layouts->emplace_back();
      NAVI_ASSIGN_OR_RETURN(Field field, ParseField(f, where, "", 0, &layouts->back()));
      schema.fields.push_back(std::move(field));
    }
  }
  if (fbs->custom_metadata()) {
    for (const fb::KeyValue* kv : *fbs->custom_metadata()) {
      if (kv == nullptr) continue;
      schema.metadata.emplace_back(kv->key() ? kv->key()->str() : "", kv->value() ? kv->value()->str() : "");
    }
  }
  return schema;
}

void CountNodesAndBuffers(const Field& field, const FieldLayout& layout, BatchShape* shape) {
  shape->nodes += 1;
  if (layout.dictionary) {
    shape->buffers += 2;  // validity, indices
    return;
  }
  switch (field.type.id) {
    case TypeId::kUtf8:
    case TypeId::kBinary:
      if (layout.layout == Layout::kView) {
        shape->buffers += 2;  // validity, views; then the variadic data buffers
        shape->view_fields += 1;
      } else {
        shape->buffers += 3;
      }
      break;
    case TypeId::kList: shape->buffers += 2; break;
    case TypeId::kFixedSizeList:
    case TypeId::kStruct: shape->buffers += 1; break;
    default: shape->buffers += 2; break;
  }
  for (size_t i = 0; i < field.type.children.size(); ++i) {
    CountNodesAndBuffers(field.type.children[i], layout.children[i], shape);
  }
}

}  // namespace navidrive::shard::internal
