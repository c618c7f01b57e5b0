#include "nusc/json.h"

#include <cstdio>
#include <cstring>
#include <memory>

#include <fmt/core.h>

#include "util/hash.h"

namespace navidrive::nusc::json {

Result<simdjson::padded_string> LoadFile(const std::string& path) {
  simdjson::padded_string text;
  const auto error = simdjson::padded_string::load(path).get(text);
  if (error) return Status::IOError("{}: cannot read: {}", path, simdjson::error_message(error));
  return text;
}

std::string Where::ToString() const {
  std::string s = *path;
  if (row >= 0) s += fmt::format(": row {}", row);
  if (!token.empty()) s += fmt::format(" (token {})", token);
  if (!field.empty()) s += fmt::format(": field '{}'", field);
  return s;
}

Status ErrorAt(const Where& w, simdjson::error_code e) {
  return Status::InvalidData("{}: {}", w.ToString(), simdjson::error_message(e));
}
Status ErrorAt(const Where& w, const std::string& what) { return Status::InvalidData("{}: {}", w.ToString(), what); }

Status ForEachObject(const std::string& path, const simdjson::padded_string& text, simdjson::ondemand::parser* parser,
                     const std::function<Status(int64_t row, Object& object)>& fn) {
  NAVI_RETURN_IF_ERROR(ForEachObject(path, text.data(), text.size(), parser, fn));
  // Trailing garbage after the array is malformed JSON too.
  std::string_view view(text.data(), text.size());
  const size_t last = view.find_last_not_of(" \t\r\n");
  if (last == std::string_view::npos || view[last] != ']') {
    return ErrorAt(Where{&path, -1, {}, {}}, "unexpected content after the top-level array");
  }
  return Status::Ok();
}

Status ForEachObject(const std::string& path, const char* text, size_t len, simdjson::ondemand::parser* parser,
                     const std::function<Status(int64_t row, Object& object)>& fn, int64_t first_row,
                     int64_t* rows_out) {
  Where where{&path, -1, {}, {}};
  if (rows_out) *rows_out = 0;
  simdjson::ondemand::document doc;
  if (auto e = parser->iterate(text, len, len + simdjson::SIMDJSON_PADDING).get(doc)) return ErrorAt(where, e);
  simdjson::ondemand::array array;
  if (auto e = doc.get_array().get(array)) return ErrorAt(where, std::string("expected a JSON array of objects: ") + simdjson::error_message(e));
  int64_t row = first_row;
  if (rows_out) *rows_out = 0;
  for (auto element : array) {
    where.row = row;
    Object object;
    if (auto e = element.get_object().get(object)) return ErrorAt(where, e);
    NAVI_RETURN_IF_ERROR(fn(row, object));
    ++row;
    if (rows_out) *rows_out = row - first_row;
  }
  // ondemand stops at the array's ']': a token after it ("[...]]", "[...] [...]") is malformed.
  const char* extra = nullptr;
  if (!doc.current_location().get(extra)) {
    where.row = -1;
    return ErrorAt(where, fmt::format("unexpected content after the top-level array (byte {} of the text parsed)",
                                      extra - text));
  }
  return Status::Ok();
}

namespace {

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

}  // namespace

Status ForEachObjectInFile(const std::string& path, simdjson::ondemand::parser* parser,
                           const std::function<Status(int64_t row, Object& object)>& fn, std::string* hash,
                           size_t chunk_bytes) {
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
  if (!file) return Status::IOError("{}: cannot read: {}", path, std::strerror(errno));
  if (std::fseek(file.get(), 0, SEEK_END) != 0) return Status::IOError("{}: cannot seek", path);
  const long size_l = std::ftell(file.get());
  if (size_l < 0) return Status::IOError("{}: cannot tell its size", path);
  const size_t size = static_cast<size_t>(size_l);
  std::rewind(file.get());
  // simdjson would only say "The JSON element does not have the requested type".
  unsigned char head[3] = {0, 0, 0};
  if (std::fread(head, 1, 3, file.get()) == 3 && head[0] == 0xEF && head[1] == 0xBB && head[2] == 0xBF) {
    return Status::InvalidData("{}: starts with a UTF-8 byte-order mark (EF BB BF), which JSON does not allow; "
                               "save the table without the BOM",
                               path);
  }
  std::rewind(file.get());
  if (chunk_bytes < 4096) chunk_bytes = 4096;
  if (size <= 2 * chunk_bytes) {
    file.reset();
    NAVI_ASSIGN_OR_RETURN(simdjson::padded_string text, LoadFile(path));
    if (hash) *hash = HashBytes(std::string_view(text.data(), text.size()));
    return ForEachObject(path, text, parser, fn);
  }

  // buf[0] is always '['; buf[1, 1 + have) holds the unparsed bytes (a partial row carried over
  // plus what was read since).
  std::vector<char> buf;
  size_t have = 0;
  auto grow = [&](size_t need) {
    if (buf.size() < 1 + need + simdjson::SIMDJSON_PADDING) buf.resize(1 + need + simdjson::SIMDJSON_PADDING);
  };
  grow(chunk_bytes * 2);
  buf[0] = '[';
  Hasher hasher;
  bool eof = false, started = false;
  int64_t row = 0;
  const Where where{&path, -1, {}, {}};
  while (true) {
    if (!eof) {
      grow(have + chunk_bytes);
      const size_t got = std::fread(buf.data() + 1 + have, 1, chunk_bytes, file.get());
      if (got < chunk_bytes) {
        if (std::ferror(file.get())) return Status::IOError("{}: read error", path);
        eof = true;
      }
      hasher.Update(std::string_view(buf.data() + 1 + have, got));
      have += got;
    }
    char* data = buf.data() + 1;
    if (!started) {  // skip to just after the top-level '['
      size_t i = 0;
      while (i < have && IsSpace(data[i])) ++i;
      if (i == have && !eof) continue;
      if (i == have || data[i] != '[') {
        // Not an array: the whole-file parser gives the precise message.
        NAVI_ASSIGN_OR_RETURN(simdjson::padded_string text, LoadFile(path));
        return ForEachObject(path, text, parser, fn);
      }
      std::memmove(data, data + i + 1, have - i - 1);
      have -= i + 1;
      started = true;
    }
    if (eof) {
      // The rest: rows and the closing ']' (then only whitespace).
      std::memset(data + have, 0, simdjson::SIMDJSON_PADDING);
      const std::string_view rest(data, have);
      const size_t last = rest.find_last_not_of(" \t\r\n");
      if (last == std::string_view::npos || rest[last] != ']') {
        return ErrorAt(where, "unexpected content after the top-level array (or the array is not closed)");
      }
      NAVI_RETURN_IF_ERROR(ForEachObject(path, buf.data(), 1 + last + 1, parser, fn, row));
      break;
    }
    // The last cut "}<ws>,<ws>{" in the buffer whose prefix does not end inside a string.
    size_t search_end = have;
    bool parsed = false;
    while (!parsed) {
      size_t cut = std::string_view::npos;
      for (size_t p = search_end; p-- > 0;) {
        if (data[p] != '}') continue;
        size_t q = p + 1;
        while (q < have && IsSpace(data[q])) ++q;
        if (q >= have || data[q] != ',') continue;
        ++q;
        while (q < have && IsSpace(data[q])) ++q;
        if (q >= have || data[q] != '{') continue;
        cut = p;
        break;
      }
      if (cut == std::string_view::npos) break;  // no complete row yet: read more
      const char saved = data[cut + 1];
      data[cut + 1] = ']';
      int64_t n = 0;
      Status st = ForEachObject(path, buf.data(), 1 + cut + 2, parser, fn, row, &n);
      data[cut + 1] = saved;
      if (!st.ok()) {
        // A '}' inside a string: the chunk ends in an unclosed string; try an earlier cut. (Only
        // when no row has been handed out yet; iterate() reports it before any row.)
        if (n == 0 && st.message().find(simdjson::error_message(simdjson::UNCLOSED_STRING)) != std::string::npos) {
          search_end = cut;
          continue;
        }
        return st;
      }
      row += n;
      // Carry the bytes after the ',' that follows the cut.
      size_t next = cut + 1;
      while (data[next] != ',') ++next;
      ++next;
      std::memmove(data, data + next, have - next);
      have -= next;
      parsed = true;
    }
  }
  if (hash) *hash = hasher.HexDigest();
  return Status::Ok();
}

Status GetString(Value& v, const Where& w, std::string_view* out) {
  if (auto e = v.get_string().get(*out)) return ErrorAt(w, e);
  return Status::Ok();
}
Status GetInt64(Value& v, const Where& w, int64_t* out) {
  if (auto e = v.get_int64().get(*out)) return ErrorAt(w, e);
  return Status::Ok();
}
Status GetDouble(Value& v, const Where& w, double* out) {
  if (auto e = v.get_double().get(*out)) return ErrorAt(w, e);
  return Status::Ok();
}
Status GetBool(Value& v, const Where& w, bool* out) {
  if (auto e = v.get_bool().get(*out)) return ErrorAt(w, e);
  return Status::Ok();
}

Status GetDoubles(Value& v, const Where& w, double* out, int n, int* count) {
  simdjson::ondemand::array array;
  if (auto e = v.get_array().get(array)) return ErrorAt(w, e);
  const int cap = n < 0 ? -n : n;
  int i = 0;
  for (auto element : array) {
    double d;
    if (auto e = element.get_double().get(d)) return ErrorAt(w, e);
    if (i >= cap) return ErrorAt(w, fmt::format("expected {} numbers, got more", cap));
    out[i++] = d;
  }
  if (n >= 0 && i != n) return ErrorAt(w, fmt::format("expected {} numbers, got {}", n, i));
  if (count) *count = i;
  return Status::Ok();
}

}  // namespace navidrive::nusc::json
