#include "shard/inspect.h"

#include <cmath>
#include <limits>
#include <map>

#include <fmt/core.h>

#include "shard/declared.h"
#include "shard/metadata.h"
#include "util/json.h"

namespace navidrive::shard {
namespace {

template <typename T>
void AppendNumber(T v, std::string* out) {
  if constexpr (std::is_floating_point_v<T>) {
    if (std::isnan(v)) {
      *out += "\"NaN\"";
      return;
    }
    if (std::isinf(v)) {
      *out += v > 0 ? "\"Infinity\"" : "\"-Infinity\"";
      return;
    }
  }
  if constexpr (sizeof(T) == 1) {
    *out += fmt::format("{}", static_cast<int>(v));
  } else {
    *out += fmt::format("{}", v);
  }
}

template <typename T>
const T* Values(const ArrayData& a) {
  return reinterpret_cast<const T*>(a.values.data);
}

// Calls f(typed pointer) for numeric arrays; returns false for other types.
template <typename F>
bool VisitNumeric(const ArrayData& a, F&& f) {
  switch (a.type().id) {
    case TypeId::kInt8: f(Values<int8_t>(a)); return true;
    case TypeId::kInt16: f(Values<int16_t>(a)); return true;
    case TypeId::kInt32: f(Values<int32_t>(a)); return true;
    case TypeId::kInt64: f(Values<int64_t>(a)); return true;
    case TypeId::kUInt8: f(Values<uint8_t>(a)); return true;
    case TypeId::kUInt16: f(Values<uint16_t>(a)); return true;
    case TypeId::kUInt32: f(Values<uint32_t>(a)); return true;
    case TypeId::kUInt64: f(Values<uint64_t>(a)); return true;
    case TypeId::kFloat32: f(Values<float>(a)); return true;
    case TypeId::kFloat64: f(Values<double>(a)); return true;
    default: return false;
  }
}

std::string CsvQuote(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

}  // namespace

void AppendValueJson(const ArrayData& a, int64_t row, std::string* out) {
  if (a.IsNull(row)) {
    *out += "null";
    return;
  }
  const DataType& t = a.type();
  if (VisitNumeric(a, [&](const auto* v) { AppendNumber(v[row], out); })) return;
  switch (t.id) {
    case TypeId::kBool: *out += BitIsSet(a.values.data, row) ? "true" : "false"; return;
    case TypeId::kUtf8:
    case TypeId::kBinary: {
      const auto* o = reinterpret_cast<const int32_t*>(a.values.data);
      const std::string_view s(reinterpret_cast<const char*>(a.data.data) + o[row], o[row + 1] - o[row]);
      if (t.id == TypeId::kUtf8) {
        AppendJsonString(s, out);
      } else {
        std::string hex;
        for (unsigned char c : s) hex += fmt::format("{:02x}", c);
        AppendJsonString(hex, out);
      }
      return;
    }
    case TypeId::kList:
    case TypeId::kFixedSizeList: {
      int64_t begin, end;
      if (t.id == TypeId::kList) {
        const auto* o = reinterpret_cast<const int32_t*>(a.values.data);
        begin = o[row];
        end = o[row + 1];
      } else {
        begin = row * t.list_size;
        end = begin + t.list_size;
      }
      out->push_back('[');
      for (int64_t i = begin; i < end; ++i) {
        if (i > begin) out->push_back(',');
        AppendValueJson(a.children[0], i, out);
      }
      out->push_back(']');
      return;
    }
    case TypeId::kStruct: {
      out->push_back('{');
      for (size_t c = 0; c < a.children.size(); ++c) {
        if (c > 0) out->push_back(',');
        AppendJsonString(t.children[c].name, out);
        out->push_back(':');
        AppendValueJson(a.children[c], row, out);
      }
      out->push_back('}');
      return;
    }
    default: *out += "null"; return;
  }
}

Status DumpRows(const ShardReader& reader, const DumpOptions& options, std::FILE* out) {
  const Schema& schema = reader.schema();
  std::string line;
  if (options.format == RowFormat::kCsv && options.header) {
    for (size_t c = 0; c < schema.fields.size(); ++c) line += (c ? "," : "") + CsvQuote(schema.fields[c].name);
    std::fprintf(out, "%s\n", line.c_str());
  }
  const int64_t end = options.limit < 0 ? reader.num_rows() : std::min(reader.num_rows(), options.offset + options.limit);
  int64_t batch_start = 0;
  for (int b = 0; b < reader.num_batches() && batch_start < end; ++b) {
    const int64_t n = reader.batch_rows(b);
    if (batch_start + n <= options.offset) {
      batch_start += n;
      continue;
    }
    NAVI_ASSIGN_OR_RETURN(RecordBatch batch, reader.ReadBatch(b));
    for (int64_t r = std::max<int64_t>(0, options.offset - batch_start); r < n && batch_start + r < end; ++r) {
      line.clear();
      if (options.format == RowFormat::kJsonl) {
        line.push_back('{');
        for (size_t c = 0; c < schema.fields.size(); ++c) {
          if (c > 0) line.push_back(',');
          AppendJsonString(schema.fields[c].name, &line);
          line.push_back(':');
          AppendValueJson(batch.columns[c], r, &line);
        }
        line.push_back('}');
      } else {
        for (size_t c = 0; c < schema.fields.size(); ++c) {
          if (c > 0) line.push_back(',');
          const ArrayData& a = batch.columns[c];
          if (a.IsNull(r)) continue;  // empty CSV field
          std::string v;
          if (a.type().id == TypeId::kUtf8) {
            const auto* o = reinterpret_cast<const int32_t*>(a.values.data);
            v.assign(reinterpret_cast<const char*>(a.data.data) + o[r], o[r + 1] - o[r]);
          } else {
            AppendValueJson(a, r, &v);
          }
          line += CsvQuote(v);
        }
      }
      line.push_back('\n');
      if (std::fwrite(line.data(), 1, line.size(), out) != line.size()) {
        return Status::IOError("writing rows of {}: output closed", reader.path());
      }
    }
    batch_start += n;
  }
  return Status::Ok();
}

namespace {

struct ColumnStats {
  int64_t nulls = 0;
  int64_t leaves = 0;
  int64_t leaf_nulls = 0;
  int64_t nans = 0;
  double min = std::numeric_limits<double>::infinity();
  double max = -std::numeric_limits<double>::infinity();
  bool numeric = false;
  bool lengths = false;  // min/max are string lengths
};

void AccumulateLeaves(const ArrayData& a, int64_t begin, int64_t end, ColumnStats* s) {
  const DataType& t = a.type();
  if (t.id == TypeId::kList || t.id == TypeId::kFixedSizeList) {
    for (int64_t i = begin; i < end; ++i) {
      if (a.IsNull(i)) continue;
      if (t.id == TypeId::kList) {
        const auto* o = reinterpret_cast<const int32_t*>(a.values.data);
        AccumulateLeaves(a.children[0], o[i], o[i + 1], s);
      } else {
        AccumulateLeaves(a.children[0], i * t.list_size, (i + 1) * t.list_size, s);
      }
    }
    return;
  }
  if (t.id == TypeId::kStruct) {  // items are counted here; the children get their own lines
    s->leaves += end - begin;
    for (int64_t i = begin; i < end; ++i) s->leaf_nulls += a.IsNull(i);
    return;
  }
  for (int64_t i = begin; i < end; ++i) {
    ++s->leaves;
    if (a.IsNull(i)) {
      ++s->leaf_nulls;
      continue;
    }
    double v = 0.0;
    if (t.id == TypeId::kBool) {
      v = BitIsSet(a.values.data, i);
      s->numeric = true;
    } else if (t.is_binary_like()) {
      const auto* o = reinterpret_cast<const int32_t*>(a.values.data);
      v = o[i + 1] - o[i];
      s->lengths = true;
    } else {
      VisitNumeric(a, [&](const auto* p) { v = static_cast<double>(p[i]); });
      s->numeric = true;
      if (std::isnan(v)) {
        ++s->nans;
        continue;
      }
    }
    s->min = std::min(s->min, v);
    s->max = std::max(s->max, v);
  }
}

void CollectColumns(const Field& f, const std::string& name, std::vector<std::pair<std::string, const Field*>>* out) {
  out->emplace_back(name, &f);
  if (f.type.id == TypeId::kStruct) {
    for (const Field& c : f.type.children) CollectColumns(c, name + "." + c.name, out);
  }
}

const ArrayData* Resolve(const RecordBatch& batch, const Schema& schema, const std::string& name) {
  // name is "a" or "a.b.c" through structs.
  size_t dot = name.find('.');
  const int top = schema.FieldIndex(name.substr(0, dot));
  if (top < 0) return nullptr;
  const ArrayData* a = &batch.columns[top];
  while (dot != std::string::npos) {
    const size_t next = name.find('.', dot + 1);
    const std::string part = name.substr(dot + 1, next == std::string::npos ? std::string::npos : next - dot - 1);
    const ArrayData* child = nullptr;
    for (size_t i = 0; i < a->type().children.size(); ++i) {
      if (a->type().children[i].name == part) child = &a->children[i];
    }
    if (child == nullptr) return nullptr;
    a = child;
    dot = next;
  }
  return a;
}

}  // namespace

Result<std::string> ComputeStats(const ShardReader& reader) {
  const Schema& schema = reader.schema();
  std::vector<std::pair<std::string, const Field*>> columns;
  for (const Field& f : schema.fields) CollectColumns(f, f.name, &columns);
  std::vector<ColumnStats> stats(columns.size());
  for (int b = 0; b < reader.num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(RecordBatch batch, reader.ReadBatch(b));
    for (size_t c = 0; c < columns.size(); ++c) {
      const ArrayData* a = Resolve(batch, schema, columns[c].first);
      if (a == nullptr) continue;
      stats[c].nulls += a->null_count;
      AccumulateLeaves(*a, 0, a->length, &stats[c]);
    }
  }
  std::string out = fmt::format("{}: {} rows in {} record batches, {} bytes, compression {}\n", reader.path(),
                                reader.num_rows(), reader.num_batches(), reader.file_size(),
                                CompressionName(reader.compression()));
  for (size_t c = 0; c < columns.size(); ++c) {
    const ColumnStats& s = stats[c];
    std::string line = fmt::format("  {:<22} {:<34} nulls {}", columns[c].first, columns[c].second->type.ToString(),
                                   s.nulls);
    if (columns[c].second->type.is_nested() && columns[c].second->type.id != TypeId::kStruct) {
      line += fmt::format("  items {} (null {})", s.leaves, s.leaf_nulls);
    }
    if (s.min <= s.max) {
      line += fmt::format("  {} [{}, {}]", s.lengths ? "length" : "min/max", s.min, s.max);
    }
    if (s.nans > 0) line += fmt::format("  NaN {}", s.nans);
    out += line + "\n";
  }
  const ShardMetadata m = ShardMetadata::FromSchema(schema);
  if (!m.schema_name.empty()) {
    out += fmt::format("  schema {} v{}, produced by {} {}\n", m.schema_name, m.schema_version, m.producer,
                       m.producer_version);
  }
  return out;
}

namespace {

// The float values of rows [lo, hi) of `a` (a float column, or lists of them, nested): the leaf
// array and its item range.
bool LeafFloats(const ArrayData& a, int64_t lo, int64_t hi, const ArrayData** leaf, int64_t* begin, int64_t* end) {
  const DataType& t = a.type();
  if (t.id == TypeId::kFloat64 || t.id == TypeId::kFloat32) {
    *leaf = &a, *begin = lo, *end = hi;
    return true;
  }
  if (t.id == TypeId::kFixedSizeList) return LeafFloats(a.children[0], lo * t.list_size, hi * t.list_size, leaf, begin, end);
  if (t.id == TypeId::kList) {
    const auto* o = reinterpret_cast<const int32_t*>(a.values.data);
    return LeafFloats(a.children[0], o[lo], o[hi], leaf, begin, end);
  }
  return false;
}

// A declared non-nullable float column holds numbers: a NaN or an infinity there is a value
// some stage failed to flag. The error names the row and column.
Status CheckFinite(const ShardReader& reader, const DeclaredSchema& declared) {
  int64_t first_row = 0;
  for (int b = 0; b < reader.num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(RecordBatch batch, reader.ReadBatch(b));
    for (const DeclaredColumn& column : declared.columns) {
      if (column.nullable || column.optional) continue;
      const int c = reader.schema().FieldIndex(column.name);
      const ArrayData* leaf = nullptr;
      int64_t begin = 0, end = 0;
      for (int64_t r = 0; c >= 0 && r < batch.num_rows; ++r) {
        if (!LeafFloats(batch.column(c), r, r + 1, &leaf, &begin, &end)) break;
        for (int64_t k = begin; k < end; ++k) {
          const double v = leaf->type().id == TypeId::kFloat64 ? reinterpret_cast<const double*>(leaf->values.data)[k]
                                                               : reinterpret_cast<const float*>(leaf->values.data)[k];
          if (leaf->IsValid(k) && !std::isfinite(v)) {
            return Status::InvalidData("{}: row {}, column '{}': value {} of the row is {}, in a column declared "
                                       "to hold numbers",
                                       reader.path(), first_row + r, column.name, k - begin, v);
          }
        }
      }
    }
    first_row += batch.num_rows;
  }
  return Status::Ok();
}

}  // namespace

Result<std::string> ValidateShard(const std::string& path) {
  ReaderOptions options;
  options.full_validation = true;
  NAVI_ASSIGN_OR_RETURN(auto reader, ShardReader::Open(path, options));
  for (int b = 0; b < reader->num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(RecordBatch batch, reader->ReadBatch(b));
    (void)batch;
  }
  std::string declared = "no declared schema named";
  if (auto name = reader->schema().GetMetadata(kMetaSchema); name && !name->empty()) {
    if (FindDeclaredSchema(*name).ok()) {
      NAVI_RETURN_IF_ERROR(CheckDeclared(reader->schema(), path, *name));
      NAVI_RETURN_IF_ERROR(CheckFinite(*reader, *FindDeclaredSchema(*name).value()));
      declared = fmt::format("matches declared schema '{}'", *name);
    } else {
      declared = fmt::format("names schema '{}', which this build does not declare", *name);
    }
  }
  return fmt::format("{}: ok: {} rows, {} record batches, {}", path, reader->num_rows(), reader->num_batches(),
                     declared);
}

namespace {

// Sequential access by global row index across record batches.
class RowCursor {
 public:
  explicit RowCursor(const ShardReader& r) : reader_(r) {}
  // Returns the batch holding global `row` and its local index.
  Result<std::pair<const RecordBatch*, int64_t>> Seek(int64_t row) {
    while (!loaded_ || row >= start_ + batch_.num_rows) {
      if (loaded_) start_ += batch_.num_rows;
      if (next_ >= reader_.num_batches()) return Status::OutOfRange("{}: row {} past the end", reader_.path(), row);
      NAVI_ASSIGN_OR_RETURN(batch_, reader_.ReadBatch(next_++));
      loaded_ = true;
    }
    return std::pair<const RecordBatch*, int64_t>(&batch_, row - start_);
  }

 private:
  const ShardReader& reader_;
  RecordBatch batch_;
  int64_t start_ = 0;
  int next_ = 0;
  bool loaded_ = false;
};

bool Close(double x, double y, const DiffOptions& o) {
  if (std::isnan(x) || std::isnan(y)) return std::isnan(x) && std::isnan(y);
  if (x == y) return true;
  const double d = std::fabs(x - y);
  return d <= o.abs_tolerance || d <= o.rel_tolerance * std::max(std::fabs(x), std::fabs(y));
}

// Compares one value; on the first difference writes where ("[3].x") and both values.
bool SameValue(const ArrayData& a, int64_t i, const ArrayData& b, int64_t j, const DiffOptions& o, std::string* where) {
  if (a.IsNull(i) || b.IsNull(j)) return a.IsNull(i) && b.IsNull(j);
  const DataType& t = a.type();
  switch (t.id) {
    case TypeId::kFloat32:
      return Close(Values<float>(a)[i], Values<float>(b)[j], o);
    case TypeId::kFloat64:
      return Close(Values<double>(a)[i], Values<double>(b)[j], o);
    case TypeId::kBool: return BitIsSet(a.values.data, i) == BitIsSet(b.values.data, j);
    case TypeId::kUtf8:
    case TypeId::kBinary: {
      const auto* oa = reinterpret_cast<const int32_t*>(a.values.data);
      const auto* ob = reinterpret_cast<const int32_t*>(b.values.data);
      return std::string_view(reinterpret_cast<const char*>(a.data.data) + oa[i], oa[i + 1] - oa[i]) ==
             std::string_view(reinterpret_cast<const char*>(b.data.data) + ob[j], ob[j + 1] - ob[j]);
    }
    case TypeId::kList:
    case TypeId::kFixedSizeList: {
      int64_t ab, ae, bb, be;
      if (t.id == TypeId::kList) {
        const auto* oa = reinterpret_cast<const int32_t*>(a.values.data);
        const auto* ob = reinterpret_cast<const int32_t*>(b.values.data);
        ab = oa[i], ae = oa[i + 1], bb = ob[j], be = ob[j + 1];
      } else {
        ab = i * t.list_size, ae = ab + t.list_size, bb = j * t.list_size, be = bb + t.list_size;
      }
      if (ae - ab != be - bb) {
        *where = fmt::format(" (length {} vs {})", ae - ab, be - bb);
        return false;
      }
      for (int64_t k = 0; k < ae - ab; ++k) {
        std::string inner;
        if (!SameValue(a.children[0], ab + k, b.children[0], bb + k, o, &inner)) {
          *where = fmt::format("[{}]{}", k, inner);
          return false;
        }
      }
      return true;
    }
    case TypeId::kStruct:
      for (size_t c = 0; c < a.children.size(); ++c) {
        std::string inner;
        if (!SameValue(a.children[c], i, b.children[c], j, o, &inner)) {
          *where = "." + t.children[c].name + inner;
          return false;
        }
      }
      return true;
    default: {
      bool same = true;
      VisitNumeric(a, [&](const auto* pa) {
        using T = std::remove_cv_t<std::remove_pointer_t<decltype(pa)>>;
        same = pa[i] == reinterpret_cast<const T*>(b.values.data)[j];
      });
      return same;
    }
  }
}

}  // namespace

Result<DiffResult> DiffShards(const ShardReader& a, const ShardReader& b, const DiffOptions& options) {
  DiffResult result;
  auto differ = [&](const std::string& line) {
    result.equal = false;
    result.report += line + "\n";
  };
  const Schema& sa = a.schema();
  const Schema& sb = b.schema();
  // Columns compared: those present in both with the same type.
  std::vector<std::pair<int, int>> common;
  for (size_t i = 0; i < sa.fields.size(); ++i) {
    const int j = sb.FieldIndex(sa.fields[i].name);
    if (j < 0) {
      differ(fmt::format("column '{}' only in {}", sa.fields[i].name, a.path()));
    } else if (!sa.fields[i].type.Equals(sb.fields[j].type)) {
      differ(fmt::format("column '{}': type {} vs {}", sa.fields[i].name, sa.fields[i].type.ToString(),
                         sb.fields[j].type.ToString()));
    } else {
      common.emplace_back(static_cast<int>(i), j);
    }
  }
  for (const Field& f : sb.fields) {
    if (sa.FieldIndex(f.name) < 0) differ(fmt::format("column '{}' only in {}", f.name, b.path()));
  }
  if (options.metadata) {
    for (const auto& [k, v] : sa.metadata) {
      const auto other = sb.GetMetadata(k);
      if (!other) {
        differ(fmt::format("metadata '{}' only in {}", k, a.path()));
      } else if (*other != v) {
        differ(fmt::format("metadata '{}': '{}' vs '{}'", k, v, *other));
      }
    }
    for (const auto& [k, v] : sb.metadata) {
      if (!sa.GetMetadata(k)) differ(fmt::format("metadata '{}' only in {}", k, b.path()));
    }
  }
  if (a.num_rows() != b.num_rows()) differ(fmt::format("rows: {} vs {}", a.num_rows(), b.num_rows()));

  const int token_col = sa.FieldIndex("token");
  std::map<std::string, int64_t> diffs_per_column;
  int reported = 0;
  RowCursor ca(a), cb(b);
  const int64_t rows = std::min(a.num_rows(), b.num_rows());
  for (int64_t r = 0; r < rows; ++r) {
    NAVI_ASSIGN_OR_RETURN(auto pa, ca.Seek(r));
    NAVI_ASSIGN_OR_RETURN(auto pb, cb.Seek(r));
    for (const auto& [i, j] : common) {
      std::string where;
      if (SameValue(pa.first->columns[i], pa.second, pb.first->columns[j], pb.second, options, &where)) continue;
      ++diffs_per_column[sa.fields[i].name];
      if (reported++ < options.max_reported) {
        std::string va, vb, token;
        AppendValueJson(pa.first->columns[i], pa.second, &va);
        AppendValueJson(pb.first->columns[j], pb.second, &vb);
        if (token_col >= 0 && sa.fields[token_col].type.id == TypeId::kUtf8) {
          token = " (token ";
          AppendValueJson(pa.first->columns[token_col], pa.second, &token);
          token += ")";
        }
        if (va.size() > 200) va = va.substr(0, 200) + "...";
        if (vb.size() > 200) vb = vb.substr(0, 200) + "...";
        differ(fmt::format("row {}{} column '{}'{}: {} vs {}", r, token, sa.fields[i].name, where, va, vb));
      } else {
        result.equal = false;
      }
    }
  }
  for (const auto& [col, n] : diffs_per_column) {
    result.report += fmt::format("column '{}': {} of {} rows differ\n", col, n, rows);
  }
  if (result.equal) {
    result.report = fmt::format("{} and {}: equal ({} rows, {} columns compared)\n", a.path(), b.path(), rows,
                                common.size());
  }
  return result;
}

}  // namespace navidrive::shard
