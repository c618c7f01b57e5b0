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

// The file's size, leaving it rewound; a UTF-8 byte-order mark is refused here because simdjson
// would only say "The JSON element does not have the requested type".
Result<size_t> SizeOfBomFreeFile(const std::string& path, std::FILE* file) {
  if (std::fseek(file, 0, SEEK_END) != 0) return Status::IOError("{}: cannot seek", path);
  const long size_l = std::ftell(file);
  if (size_l < 0) return Status::IOError("{}: cannot tell its size", path);
  std::rewind(file);
  unsigned char head[3] = {0, 0, 0};
  if (std::fread(head, 1, 3, file) == 3 && head[0] == 0xEF && head[1] == 0xBB && head[2] == 0xBF) {
    return Status::InvalidData("{}: starts with a UTF-8 byte-order mark (EF BB BF), which JSON does not allow; "
                               "save the table without the BOM",
                               path);
  }
  std::rewind(file);
  return static_cast<size_t>(size_l);
}

// The streamed reading of ForEachObjectInFile (see json.h): chunks are appended to one buffer,
// and each run of complete rows in it is parsed as an array of its own.
class ChunkedArray {
 public:
  ChunkedArray(const std::string& path, std::FILE* file, size_t chunk_bytes, simdjson::ondemand::parser* parser,
               const std::function<Status(int64_t row, Object& object)>& fn)
      : path_(path), file_(file), chunk_bytes_(chunk_bytes), parser_(parser), fn_(fn) {}

  Status Run(std::string* hash) {
    Grow(chunk_bytes_ * 2);
    buf_[0] = '[';
    while (true) {
      if (!eof_) NAVI_RETURN_IF_ERROR(ReadChunk());
      if (!started_) {
        const Start start = SkipOpeningBracket();
        if (start == Start::kNeedMore) continue;
        if (start == Start::kNotArray) {
          // The whole-file parser gives the precise message.
          NAVI_ASSIGN_OR_RETURN(simdjson::padded_string text, LoadFile(path_));
          return ForEachObject(path_, text, parser_, fn_);
        }
      }
      if (eof_) {
        NAVI_RETURN_IF_ERROR(ParseRest());
        break;
      }
      NAVI_RETURN_IF_ERROR(ParseCompleteRows());
    }
    if (hash) *hash = hasher_.HexDigest();
    return Status::Ok();
  }

 private:
  enum class Start { kStarted, kNeedMore, kNotArray };

  // buf_[0] is always '['; data() = buf_[1, 1 + have_) holds the unparsed bytes (a partial row
  // carried over plus what was read since).
  char* data() { return buf_.data() + 1; }

  void Grow(size_t need) {
    if (buf_.size() < 1 + need + simdjson::SIMDJSON_PADDING) buf_.resize(1 + need + simdjson::SIMDJSON_PADDING);
  }

  Status ReadChunk() {
    Grow(have_ + chunk_bytes_);
    const size_t got = std::fread(data() + have_, 1, chunk_bytes_, file_);
    if (got < chunk_bytes_) {
      if (std::ferror(file_)) return Status::IOError("{}: read error", path_);
      eof_ = true;
    }
    hasher_.Update(std::string_view(data() + have_, got));
    have_ += got;
    return Status::Ok();
  }

  // Drops everything up to just after the top-level '['.
  Start SkipOpeningBracket() {
    size_t i = 0;
    while (i < have_ && IsSpace(data()[i])) ++i;
    if (i == have_ && !eof_) return Start::kNeedMore;
    if (i == have_ || data()[i] != '[') return Start::kNotArray;
    std::memmove(data(), data() + i + 1, have_ - i - 1);
    have_ -= i + 1;
    started_ = true;
    return Start::kStarted;
  }

  // At the end of the file: the rows left and the closing ']' (then only whitespace).
  Status ParseRest() {
    std::memset(data() + have_, 0, simdjson::SIMDJSON_PADDING);
    const std::string_view rest(data(), have_);
    const size_t last = rest.find_last_not_of(" \t\r\n");
    if (last == std::string_view::npos || rest[last] != ']') {
      return ErrorAt(Where{&path_, -1, {}, {}},
                     "unexpected content after the top-level array (or the array is not closed)");
    }
    return ForEachObject(path_, buf_.data(), 1 + last + 1, parser_, fn_, row_);
  }

  // The last "}<ws>,<ws>{" before `end`, at the '}'; npos when there is none.
  size_t LastCutBefore(size_t end) {
    char* d = data();
    for (size_t p = end; p-- > 0;) {
      if (d[p] != '}') continue;
      size_t q = p + 1;
      while (q < have_ && IsSpace(d[q])) ++q;
      if (q >= have_ || d[q] != ',') continue;
      ++q;
      while (q < have_ && IsSpace(d[q])) ++q;
      if (q >= have_ || d[q] != '{') continue;
      return p;
    }
    return std::string_view::npos;
  }

  // Hands out the rows before the last cut whose prefix does not end inside a string, and keeps
  // the bytes after it; with no complete row yet, keeps everything for the next chunk.
  Status ParseCompleteRows() {
    char* d = data();
    size_t search_end = have_;
    while (true) {
      const size_t cut = LastCutBefore(search_end);
      if (cut == std::string_view::npos) return Status::Ok();
      const char saved = d[cut + 1];
      d[cut + 1] = ']';
      int64_t n = 0;
      Status st = ForEachObject(path_, buf_.data(), 1 + cut + 2, parser_, fn_, row_, &n);
      d[cut + 1] = saved;
      if (!st.ok()) {
        // A '}' inside a string: the chunk ends in an unclosed string; try an earlier cut. (Only
        // when no row has been handed out yet; iterate() reports it before any row.)
        if (n == 0 && st.message().find(simdjson::error_message(simdjson::UNCLOSED_STRING)) != std::string::npos) {
          search_end = cut;
          continue;
        }
        return st;
      }
      row_ += n;
      // Carry the bytes after the ',' that follows the cut.
      size_t next = cut + 1;
      while (d[next] != ',') ++next;
      ++next;
      std::memmove(d, d + next, have_ - next);
      have_ -= next;
      return Status::Ok();
    }
  }

  const std::string& path_;
  std::FILE* file_;
  const size_t chunk_bytes_;
  simdjson::ondemand::parser* parser_;
  const std::function<Status(int64_t row, Object& object)>& fn_;
  std::vector<char> buf_;
  size_t have_ = 0;
  Hasher hasher_;
  bool eof_ = false, started_ = false;
  int64_t row_ = 0;
};

}  // namespace

Status ForEachObjectInFile(const std::string& path, simdjson::ondemand::parser* parser,
                           const std::function<Status(int64_t row, Object& object)>& fn, std::string* hash,
                           size_t chunk_bytes) {
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
  if (!file) return Status::IOError("{}: cannot read: {}", path, std::strerror(errno));
  NAVI_ASSIGN_OR_RETURN(const size_t size, SizeOfBomFreeFile(path, file.get()));
  if (chunk_bytes < 4096) chunk_bytes = 4096;
  if (size <= 2 * chunk_bytes) {
    file.reset();
    NAVI_ASSIGN_OR_RETURN(simdjson::padded_string text, LoadFile(path));
    if (hash) *hash = HashBytes(std::string_view(text.data(), text.size()));
    return ForEachObject(path, text, parser, fn);
  }
  return ChunkedArray(path, file.get(), chunk_bytes, parser, fn).Run(hash);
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
