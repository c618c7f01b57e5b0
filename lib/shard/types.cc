#include "shard/types.h"

#include <cctype>
#include <charconv>

#include <fmt/core.h>

namespace navidrive::shard {

const char* TypeIdName(TypeId id) {
  switch (id) {
    case TypeId::kBool: return "bool";
    case TypeId::kInt8: return "int8";
    case TypeId::kInt16: return "int16";
    case TypeId::kInt32: return "int32";
    case TypeId::kInt64: return "int64";
    case TypeId::kUInt8: return "uint8";
    case TypeId::kUInt16: return "uint16";
    case TypeId::kUInt32: return "uint32";
    case TypeId::kUInt64: return "uint64";
    case TypeId::kFloat32: return "float32";
    case TypeId::kFloat64: return "float64";
    case TypeId::kUtf8: return "utf8";
    case TypeId::kBinary: return "binary";
    case TypeId::kList: return "list";
    case TypeId::kFixedSizeList: return "fixed_size_list";
    case TypeId::kStruct: return "struct";
  }
  return "?";
}

DataType DataType::List(DataType item, bool item_nullable) {
  DataType t{TypeId::kList, 0, {}};
  t.children.push_back(Field{"item", std::move(item), item_nullable, {}});
  return t;
}

DataType DataType::FixedSizeList(DataType item, int32_t list_size, bool item_nullable) {
  DataType t{TypeId::kFixedSizeList, list_size, {}};
  t.children.push_back(Field{"item", std::move(item), item_nullable, {}});
  return t;
}

DataType DataType::Struct(std::vector<Field> fields) { return DataType{TypeId::kStruct, 0, std::move(fields)}; }

int DataType::byte_width() const {
  switch (id) {
    case TypeId::kInt8:
    case TypeId::kUInt8: return 1;
    case TypeId::kInt16:
    case TypeId::kUInt16: return 2;
    case TypeId::kInt32:
    case TypeId::kUInt32:
    case TypeId::kFloat32: return 4;
    case TypeId::kInt64:
    case TypeId::kUInt64:
    case TypeId::kFloat64: return 8;
    default: return 0;
  }
}

const Field& DataType::item() const {
  NAVI_CHECK_MSG((id == TypeId::kList || id == TypeId::kFixedSizeList) && children.size() == 1, ToString());
  return children[0];
}

std::string DataType::ToString() const {
  switch (id) {
    case TypeId::kList: return fmt::format("list<{}>", children.at(0).type.ToString());
    case TypeId::kFixedSizeList:
      return fmt::format("fixed_size_list<{}, {}>", children.at(0).type.ToString(), list_size);
    case TypeId::kStruct: {
      std::string s = "struct<";
      for (size_t i = 0; i < children.size(); ++i) {
        if (i > 0) s += ", ";
        s += children[i].name + ": " + children[i].type.ToString();
      }
      return s + ">";
    }
    default: return TypeIdName(id);
  }
}

bool DataType::Equals(const DataType& other) const {
  if (id != other.id || list_size != other.list_size || children.size() != other.children.size()) return false;
  for (size_t i = 0; i < children.size(); ++i) {
    if (id == TypeId::kStruct && children[i].name != other.children[i].name) return false;
    if (!children[i].type.Equals(other.children[i].type)) return false;
  }
  return true;
}

int Schema::FieldIndex(std::string_view name) const {
  for (size_t i = 0; i < fields.size(); ++i) {
    if (fields[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

std::optional<std::string> Schema::GetMetadata(std::string_view key) const {
  for (const auto& [k, v] : metadata) {
    if (k == key) return v;
  }
  return std::nullopt;
}

void Schema::SetMetadata(const std::string& key, std::string value) {
  for (auto& [k, v] : metadata) {
    if (k == key) {
      v = std::move(value);
      return;
    }
  }
  metadata.emplace_back(key, std::move(value));
}

std::string Schema::ToString() const {
  std::string s;
  for (const auto& f : fields) {
    s += fmt::format("{}: {}{}\n", f.name, f.type.ToString(), f.nullable ? "" : " not null");
  }
  return s;
}

namespace {

class TypeParser {
 public:
  explicit TypeParser(std::string_view text) : text_(text) {}

  Result<DataType> ParseAll() {
    NAVI_ASSIGN_OR_RETURN(DataType t, ParseType());
    SkipSpace();
    if (pos_ != text_.size()) return Error("unexpected trailing text");
    return t;
  }

 private:
  void SkipSpace() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
  }
  bool Consume(char c) {
    SkipSpace();
    if (pos_ < text_.size() && text_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  std::string_view Word() {
    SkipSpace();
    const size_t start = pos_;
    while (pos_ < text_.size() &&
           (std::isalnum(static_cast<unsigned char>(text_[pos_])) || text_[pos_] == '_')) {
      ++pos_;
    }
    return text_.substr(start, pos_ - start);
  }
  Status Error(const char* what) const {
    return Status::InvalidArgument("type '{}': {} at position {}", text_, what, pos_);
  }

  Result<DataType> ParseType() {
    const std::string_view w = Word();
    static constexpr TypeId kScalars[] = {TypeId::kBool,   TypeId::kInt8,    TypeId::kInt16,   TypeId::kInt32,
                                          TypeId::kInt64,  TypeId::kUInt8,   TypeId::kUInt16,  TypeId::kUInt32,
                                          TypeId::kUInt64, TypeId::kFloat32, TypeId::kFloat64, TypeId::kUtf8,
                                          TypeId::kBinary};
    for (TypeId id : kScalars) {
      if (w == TypeIdName(id)) return DataType{id, 0, {}};
    }
    if (w == "list") {
      if (!Consume('<')) return Error("expected '<'");
      NAVI_ASSIGN_OR_RETURN(DataType item, ParseType());
      if (!Consume('>')) return Error("expected '>'");
      return DataType::List(std::move(item));
    }
    if (w == "fixed_size_list") {
      if (!Consume('<')) return Error("expected '<'");
      NAVI_ASSIGN_OR_RETURN(DataType item, ParseType());
      if (!Consume(',')) return Error("expected ','");
      const std::string_view n = Word();
      int32_t size = 0;
      auto [ptr, ec] = std::from_chars(n.data(), n.data() + n.size(), size);
      if (ec != std::errc() || ptr != n.data() + n.size() || size <= 0) return Error("expected a positive list size");
      if (!Consume('>')) return Error("expected '>'");
      return DataType::FixedSizeList(std::move(item), size);
    }
    if (w == "struct") {
      if (!Consume('<')) return Error("expected '<'");
      std::vector<Field> fields;
      if (!Consume('>')) {
        do {
          const std::string_view name = Word();
          if (name.empty()) return Error("expected a field name");
          if (!Consume(':')) return Error("expected ':'");
          NAVI_ASSIGN_OR_RETURN(DataType t, ParseType());
          fields.push_back(Field{std::string(name), std::move(t), true, {}});
        } while (Consume(','));
        if (!Consume('>')) return Error("expected '>' or ','");
      }
      return DataType::Struct(std::move(fields));
    }
    return Error("unknown type name");
  }

  std::string_view text_;
  size_t pos_ = 0;
};

}  // namespace

Result<DataType> ParseDataType(std::string_view text) { return TypeParser(text).ParseAll(); }

}  // namespace navidrive::shard
