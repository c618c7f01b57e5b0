// The chunked JSON-array reader (nusc::json::ForEachObjectInFile): rows cut at every kind of byte
// (inside strings, escapes and numbers) come out the same as a whole-file parse would give, and
// malformed input is an error naming the file, on both the whole-file and the chunked path.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "nusc/json.h"
#include "util/hash.h"

namespace navidrive::nusc::json {
namespace {

constexpr size_t kChunk = 4096;  // the reader's smallest chunk

std::string TempPath(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() / ("navidrive_json_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

// One row as the test wrote it: the values a correct parser must return.
struct Row {
  std::string token, note;
  int64_t n = 0;
  double x = 0;
  std::vector<double> v;
};

bool operator==(const Row& a, const Row& b) {
  return a.token == b.token && a.note == b.note && a.n == b.n && a.x == b.x && a.v == b.v;
}

std::ostream& operator<<(std::ostream& os, const Row& r) {
  return os << "{" << r.token << ", '" << r.note << "', " << r.n << ", " << r.x << ", " << r.v.size() << " numbers}";
}

// Kinds of byte the generator records, to prove the chunk ends fall where they should.
enum ByteKind : char { kOther = 0, kInString = 1, kInEscape = 2, kInNumber = 3 };

// The JSON text of `rows` (after `lead` spaces), and the kind of each byte.
struct Doc {
  std::string text;
  std::string kinds;
  std::vector<Row> rows;
  void Put(const std::string& s, ByteKind kind) {
    text += s;
    kinds.append(s.size(), kind);
  }
  // A JSON string given as (raw pieces, escaped?) with its decoded value.
  void PutString(const std::vector<std::pair<std::string, bool>>& pieces) {
    Put("\"", kOther);
    for (const auto& [piece, escape] : pieces) Put(piece, escape ? kInEscape : kInString);
    Put("\"", kOther);
  }
};

// Note values: (JSON pieces, decoded). Each has '}', ',' and '{' inside the string so that a
// cutter that ignored strings would cut there.
struct Note {
  std::vector<std::pair<std::string, bool>> pieces;
  std::string decoded;
};

std::vector<Note> Notes() {
  return {
      {{{"x}, {", false}, {"\\\"", true}, {"token", false}, {"\\\"", true}, {": 1}, {y", false}},
       "x}, {\"token\": 1}, {y"},
      {{{"a", false}, {"\\\\", true}, {"\\\"", true}, {"}, {", false}, {"\\\\", true}, {"\\\\", true}}, "a\\\"}, {\\\\"},
      {{{"caf", false}, {"\\u00e9", true}, {" ", false}, {"\\ud83d\\ude97", true}, {" }, {", false}},
       "caf\xc3\xa9 \xf0\x9f\x9a\x97 }, {"},
      {{{"tab", false}, {"\\t", true}, {"nl", false}, {"\\n", true}, {"slash", false}, {"\\/", true}, {"}, {", false}},
       "tab\tnl\nslash/}, {"},
      {{{"plain }, { text", false}}, "plain }, { text"},
  };
}

Doc MakeDoc(int num_rows, int lead) {
  Doc d;
  d.Put(std::string(static_cast<size_t>(lead), ' '), kOther);
  d.Put("[\n", kOther);
  const std::vector<Note> notes = Notes();
  // Numbers written exactly as text; the expected values are the literals' own values.
  const char* xs_text[] = {"0.125", "-1234.5", "6.02214076e23", "1.5e-7", "-0.0", "42", "3.0000000000000004"};
  const double xs[] = {0.125, -1234.5, 6.02214076e23, 1.5e-7, -0.0, 42, 3.0000000000000004};
  for (int i = 0; i < num_rows; ++i) {
    Row r;
    r.token = "tok" + std::to_string(i) + std::string(static_cast<size_t>(i % 37), 'z');
    const Note& note = notes[static_cast<size_t>(i) % notes.size()];
    r.note = note.decoded;
    r.n = static_cast<int64_t>(i) * 7919 - 123456789012LL;
    r.x = xs[i % 7];
    const int nv = i % 5;
    for (int k = 0; k < nv; ++k) r.v.push_back(k * 0.5 - i);
    if (i > 0) d.Put(i % 3 == 0 ? ",\n  " : ", ", kOther);
    d.Put("{\"token\": ", kOther);
    d.PutString({{r.token, false}});
    d.Put(", \"note\": ", kOther);
    d.PutString(note.pieces);
    d.Put(", \"n\": ", kOther);
    d.Put(std::to_string(r.n), kInNumber);
    d.Put(", \"x\": ", kOther);
    d.Put(xs_text[i % 7], kInNumber);
    d.Put(", \"v\": [", kOther);
    for (int k = 0; k < nv; ++k) {
      if (k) d.Put(", ", kOther);
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.17g", r.v[k]);
      d.Put(buf, kInNumber);
    }
    d.Put("], \"empty\": {}, \"flag\": true, \"none\": null}", kOther);
    d.rows.push_back(std::move(r));
  }
  d.Put("\n]\n", kOther);
  return d;
}

// Reads every field of every row the way the table readers do (one pass over the object).
Status ReadRows(const std::string& path, size_t chunk, std::vector<Row>* rows, std::string* hash = nullptr) {
  simdjson::ondemand::parser parser;
  rows->clear();
  return ForEachObjectInFile(
      path, &parser,
      [&](int64_t row, Object& object) -> Status {
        if (row != static_cast<int64_t>(rows->size())) return Status::Internal("row {} out of order", row);
        Row r;
        for (auto field_result : object) {
          simdjson::ondemand::field field;
          Where w{&path, row, {}, {}};
          if (auto e = std::move(field_result).get(field)) return ErrorAt(w, e);
          std::string_view key;
          if (auto e = field.unescaped_key().get(key)) return ErrorAt(w, e);
          w.field = key;
          Value& v = field.value();
          std::string_view s;
          if (key == "token") {
            NAVI_RETURN_IF_ERROR(GetString(v, w, &s));
            r.token = s;
          } else if (key == "note") {
            NAVI_RETURN_IF_ERROR(GetString(v, w, &s));
            r.note = s;
          } else if (key == "n") {
            NAVI_RETURN_IF_ERROR(GetInt64(v, w, &r.n));
          } else if (key == "x") {
            NAVI_RETURN_IF_ERROR(GetDouble(v, w, &r.x));
          } else if (key == "v") {
            double buf[8];
            int count = 0;
            NAVI_RETURN_IF_ERROR(GetDoubles(v, w, buf, -8, &count));
            r.v.assign(buf, buf + count);
          } else if (key == "flag") {
            bool b;
            NAVI_RETURN_IF_ERROR(GetBool(v, w, &b));
          }
        }
        rows->push_back(std::move(r));
        return Status::Ok();
      },
      hash, chunk);
}

TEST(JsonChunks, CutsInsideStringsEscapesAndNumbers) {
  const std::string path = TempPath("chunks.json");
  int hit_string = 0, hit_escape = 0, hit_number = 0;
  for (int lead = 0; lead < 48; ++lead) {
    const Doc doc = MakeDoc(260, lead);
    ASSERT_GT(doc.text.size(), 2 * kChunk) << "must take the chunked path";
    // The reader reads kChunk bytes at a time: the chunk ends sit at these file offsets.
    for (size_t off = kChunk; off < doc.text.size(); off += kChunk) {
      hit_string += doc.kinds[off - 1] == kInString && doc.kinds[off] == kInString;
      hit_escape += doc.kinds[off - 1] == kInEscape && doc.kinds[off] == kInEscape;
      hit_number += doc.kinds[off - 1] == kInNumber && doc.kinds[off] == kInNumber;
    }
    WriteFile(path, doc.text);
    std::vector<Row> rows;
    std::string hash;
    const Status st = ReadRows(path, kChunk, &rows, &hash);
    ASSERT_TRUE(st.ok()) << "lead " << lead << ": " << st.ToString();
    ASSERT_EQ(rows.size(), doc.rows.size()) << "lead " << lead;
    for (size_t i = 0; i < rows.size(); ++i) ASSERT_EQ(rows[i], doc.rows[i]) << "lead " << lead << " row " << i;
    ASSERT_EQ(hash, HashBytes(doc.text)) << "lead " << lead;
    // The whole-file path (one chunk larger than the file) agrees.
    std::vector<Row> whole;
    std::string whole_hash;
    ASSERT_TRUE(ReadRows(path, size_t{1} << 24, &whole, &whole_hash).ok());
    ASSERT_EQ(whole, rows);
    ASSERT_EQ(whole_hash, hash);
  }
  // The sweep did put chunk ends inside each kind of token.
  EXPECT_GT(hit_string, 0);
  EXPECT_GT(hit_escape, 0);
  EXPECT_GT(hit_number, 0);
}

TEST(JsonChunks, RowLargerThanAChunk) {
  const std::string path = TempPath("big_row.json");
  const std::string big(3 * kChunk + 17, 'q');
  std::string text = "[{\"token\": \"a\", \"note\": \"" + big + "\"}, {\"token\": \"b\", \"note\": \"}, {\"}";
  for (int i = 0; i < 200; ++i) text += ", {\"token\": \"r" + std::to_string(i) + "\", \"n\": " + std::to_string(i) + "}";
  text += "]";
  WriteFile(path, text);
  std::vector<Row> rows;
  const Status st = ReadRows(path, kChunk, &rows);
  ASSERT_TRUE(st.ok()) << st.ToString();
  ASSERT_EQ(rows.size(), 202u);
  EXPECT_EQ(rows[0].note, big);
  EXPECT_EQ(rows[1].note, "}, {");
  EXPECT_EQ(rows[201].token, "r199");
  EXPECT_EQ(rows[201].n, 199);
}

TEST(JsonChunks, EmptyArray) {
  const std::string path = TempPath("empty_array.json");
  for (const char* text : {"[]", " [ ] \n", "\n[\n]"}) {
    WriteFile(path, text);
    std::vector<Row> rows;
    const Status st = ReadRows(path, kChunk, &rows);
    EXPECT_TRUE(st.ok()) << text << ": " << st.ToString();
    EXPECT_TRUE(rows.empty());
  }
}

// Malformed files: an error that names the file, whether the file is read whole (small) or in
// chunks (the same defect after 2+ chunks of good rows).
struct Bad {
  const char* name;
  std::string head, tail;  // the file is head + (good rows) + tail
};

TEST(JsonChunks, MalformedInputNamesTheFile) {
  std::string good;
  for (int i = 0; i < 700; ++i) good += "{\"token\": \"g" + std::to_string(i) + "\", \"n\": " + std::to_string(i) + "}, ";
  ASSERT_GT(good.size(), 3 * kChunk);
  const std::vector<Bad> cases = {
      {"empty", "", ""},
      {"whitespace", "  \n ", ""},
      {"not_an_array", "{\"token\": \"a\", ", "\"n\": 1}"},
      {"not_closed", "[", "{\"token\": \"z\"}"},
      {"not_closed_comma", "[", "{\"token\": \"z\"},"},
      {"cut_in_row", "[", "{\"token\": \"z\", \"n\": 1"},
      {"cut_in_string", "[", "{\"token\": \"z"},
      {"cut_in_string_with_brace", "[", "{\"token\": \"z}, {\"}, {\"tok"},
      {"row_is_number", "[", "5]"},
      {"row_is_array", "[", "[1, 2]]"},
      {"bad_number", "[", "{\"token\": \"z\", \"n\": 12.3.4}]"},
      {"bad_literal", "[", "{\"token\": \"z\", \"flag\": ture}]"},
      {"bad_escape", "[", "{\"token\": \"a\\qb\"}]"},
      {"missing_comma", "[", "{\"token\": \"y\"} {\"token\": \"z\"}]"},
      {"missing_colon", "[", "{\"token\" \"z\"}]"},
      {"trailing_garbage", "[", "{\"token\": \"z\"}] x"},
      {"second_close", "[", "{\"token\": \"z\"}]]"},
      {"second_array", "[", "{\"token\": \"z\"}] [{}]"},
      {"wrong_type", "[", "{\"token\": 7}]"},
      {"nul_byte", "[", std::string("{\"token\": \"z\"}\0]", 16)},
      // Larger than two chunks without rows: the chunked path's own checks.
      {"big_not_an_array", "{\"pad\": \"" + std::string(3 * kChunk, 'p') + "\", ", "\"n\": 1}"},
      {"big_whitespace", std::string(3 * kChunk, ' '), ""},
      {"big_string_not_closed", "[{\"pad\": \"" + std::string(3 * kChunk, 'p'), ""},
  };
  for (const Bad& bad : cases) {
    for (const bool chunked : {false, true}) {
      const std::string path = TempPath(std::string(bad.name) + (chunked ? "_chunked" : "_small") + ".json");
      // Good rows only between '[' and the defect (a file that is not an array gets none).
      const bool has_rows = bad.head == "[";
      const std::string text = bad.head + (chunked && has_rows ? good : std::string()) + bad.tail;
      if (chunked && !has_rows && text.size() <= 2 * kChunk) continue;
      WriteFile(path, text);
      std::vector<Row> rows;
      const Status st = ReadRows(path, kChunk, &rows);
      EXPECT_FALSE(st.ok()) << bad.name << (chunked ? " (chunked)" : " (small)") << ": accepted";
      EXPECT_NE(st.message().find(path), std::string::npos)
          << bad.name << (chunked ? " (chunked)" : " (small)") << ": " << st.ToString();
    }
  }
}

TEST(JsonChunks, MissingFileIsAnIOError) {
  const std::string path = TempPath("does_not_exist.json");
  std::vector<Row> rows;
  const Status st = ReadRows(path, kChunk, &rows);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find(path), std::string::npos) << st.ToString();
}

}  // namespace
}  // namespace navidrive::nusc::json
