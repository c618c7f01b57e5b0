// Other Arrow writers' layouts of the types we read — Utf8View / BinaryView, LargeUtf8 /
// LargeBinary / LargeList, dictionary-encoded utf8 — in files laid out by hand (ipc_bytes.h): the
// reader presents them as utf8, binary and list with the values the bytes spell out, and refuses
// out-of-range views, offsets and indices naming file, column and row.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "ipc_bytes.h"
#include "shard/builder.h"
#include "shard/inspect.h"
#include "shard/reader.h"

namespace navidrive::shard {
namespace {

using testing::ipc::BatchSpec;
using testing::ipc::Bits;
using testing::ipc::DictionarySpec;
using testing::ipc::FieldSpec;
using testing::ipc::InlineView;
using testing::ipc::Raw;
using testing::ipc::RefView;
namespace fb = arrowfb;

std::string WriteFile(const std::string& name, const std::string& bytes) {
  const auto dir = std::filesystem::temp_directory_path() / ("navidrive_layouts_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / name).string();
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

// Every value of every column as JSON, row by row ("null" for nulls), across batches.
Result<std::vector<std::vector<std::string>>> ReadAllJson(const std::string& path, ReaderOptions options = {true}) {
  NAVI_ASSIGN_OR_RETURN(auto reader, ShardReader::Open(path, options));
  std::vector<std::vector<std::string>> columns(reader->schema().fields.size());
  for (int b = 0; b < reader->num_batches(); ++b) {
    NAVI_ASSIGN_OR_RETURN(RecordBatch batch, reader->ReadBatch(b));
    for (size_t c = 0; c < columns.size(); ++c) {
      for (int64_t r = 0; r < batch.num_rows; ++r) {
        std::string v;
        AppendValueJson(batch.columns[c], r, &v);
        columns[c].push_back(v);
      }
    }
  }
  return columns;
}

std::string SchemaOf(const std::string& path) {
  auto reader = ShardReader::Open(path);
  return reader.ok() ? (*reader)->schema().ToString() : reader.status().ToString();
}

using Strings = std::vector<std::string>;

// token: Utf8View, 6 rows. Data buffer 0 holds "thirteen byte", buffer 1 "xyz" then the 27-byte
// string; the null row's view is garbage that must never be followed.
BatchSpec ViewBatch(std::string view0 = RefView(13, "thir", 0, 0)) {
  BatchSpec b;
  b.length = 6;
  b.nodes = {fb::FieldNode(6, 1)};
  b.buffers = {Bits({1, 0, 1, 1, 1, 1}),
               InlineView("short") + RefView(100, "zzzz", 9, 999) + RefView(27, "a st", 1, 3) + InlineView("") +
                   InlineView("exactly12byt") + view0,
               "thirteen byte", "xyza string longer than twelve"};
  b.variadic = std::vector<int64_t>{2};
  return b;
}

TEST(ForeignLayouts, Utf8ViewReadsAsUtf8) {
  const std::string path =
      WriteFile("view.arrow", testing::ipc::BuildFile({FieldSpec{"token", fb::Type::Utf8View}}, {}, {ViewBatch()}));
  EXPECT_EQ(SchemaOf(path), "token: utf8\n");
  auto values = ReadAllJson(path);
  ASSERT_TRUE(values.ok()) << values.status().ToString();
  EXPECT_EQ((*values)[0], (Strings{R"("short")", "null", R"("a string longer than twelve")", R"("")",
                                   R"("exactly12byt")", R"("thirteen byte")"}));
  // What typed readers use: the plain utf8 view with int32 offsets.
  auto reader = ShardReader::Open(path);
  ASSERT_TRUE(reader.ok());
  auto tokens = ReadStringColumn(**reader, "token");
  ASSERT_TRUE(tokens.ok()) << tokens.status().ToString();
  EXPECT_EQ((*tokens)[2], "a string longer than twelve");
  EXPECT_EQ((*tokens)[1], std::nullopt);
}

TEST(ForeignLayouts, BinaryViewReadsAsBinaryAcrossBatches) {
  BatchSpec b1;
  b1.length = 2;
  b1.nodes = {fb::FieldNode(2, 0)};
  b1.buffers = {"", InlineView(std::string("\0\x01\x02", 3)) + RefView(14, "0123", 0, 2), "..0123456789abcd"};
  b1.variadic = std::vector<int64_t>{1};
  BatchSpec b2;  // no variadic buffers at all: every value inline
  b2.length = 1;
  b2.nodes = {fb::FieldNode(1, 0)};
  b2.buffers = {"", InlineView("\xff")};
  b2.variadic = std::vector<int64_t>{0};
  const std::string path =
      WriteFile("binview.arrow", testing::ipc::BuildFile({FieldSpec{"raw", fb::Type::BinaryView}}, {}, {b1, b2}));
  EXPECT_EQ(SchemaOf(path), "raw: binary\n");
  auto values = ReadAllJson(path);
  ASSERT_TRUE(values.ok()) << values.status().ToString();
  // Binary values print as hex.
  EXPECT_EQ((*values)[0], (Strings{R"("000102")", R"("3031323334353637383961626364")", R"("ff")"}));
}

// name: LargeUtf8 ["ab", "", null, "cde"]; raw: LargeBinary ["\x01", ""]-like; ids: LargeList<int32>.
TEST(ForeignLayouts, LargeOffsetsReadAsPlainTypes) {
  FieldSpec ids{"ids", fb::Type::LargeList, {FieldSpec{"item", fb::Type::Int}}};
  BatchSpec b;
  b.length = 4;
  b.nodes = {fb::FieldNode(4, 1), fb::FieldNode(4, 0), fb::FieldNode(4, 0), fb::FieldNode(4, 0)};
  b.buffers = {Bits({1, 1, 0, 1}), Raw<int64_t>({0, 2, 2, 2, 5}), "abcde",                   // name
               "", Raw<int64_t>({0, 1, 1, 3, 3}), "\x07\x08\x09",                         // raw
               "", Raw<int64_t>({0, 2, 2, 3, 4}),                                          // ids
               "", Raw<int32_t>({1, 2, 3, -4})};                                           // ids.item
  const std::string path = WriteFile(
      "large.arrow", testing::ipc::BuildFile({FieldSpec{"name", fb::Type::LargeUtf8},
                                              FieldSpec{"raw", fb::Type::LargeBinary}, ids},
                                             {}, {b}));
  EXPECT_EQ(SchemaOf(path), "name: utf8\nraw: binary\nids: list<int32>\n");
  auto values = ReadAllJson(path);
  ASSERT_TRUE(values.ok()) << values.status().ToString();
  EXPECT_EQ((*values)[0], (Strings{R"("ab")", R"("")", "null", R"("cde")"}));
  EXPECT_EQ((*values)[1], (Strings{R"("07")", R"("")", R"("0809")", R"("")"}));
  EXPECT_EQ((*values)[2], (Strings{"[1,2]", "[]", "[3]", "[-4]"}));
}

// Nested views and int64 offsets: image paths as fixed_size_list<Utf8View, 2>, agents as
// LargeList<struct<cls: Utf8View>> (what polars writes for our list<struct<...>> columns).
TEST(ForeignLayouts, NestedViewsAndLargeLists) {
  FieldSpec paths{"paths", fb::Type::FixedSizeList, {FieldSpec{"item", fb::Type::Utf8View}}};
  paths.list_size = 2;
  FieldSpec agents{"agents", fb::Type::LargeList,
                   {FieldSpec{"item", fb::Type::Struct_, {FieldSpec{"cls", fb::Type::Utf8View}}}}};
  BatchSpec b;
  b.length = 2;
  b.nodes = {fb::FieldNode(2, 0), fb::FieldNode(4, 0), fb::FieldNode(2, 0), fb::FieldNode(3, 0),
             fb::FieldNode(3, 0)};
  b.buffers = {"",                                                                            // paths
               "", InlineView("a.jpg") + InlineView("b.jpg") + RefView(16, "samp", 0, 0) + InlineView("d"),
               "samples/CAM_BACK",                                                            // paths.item
               "", Raw<int64_t>({0, 1, 3}),                                                   // agents
               "",                                                                            // agents.item
               "", InlineView("car") + InlineView("truck") + RefView(13, "pede", 0, 1), "xpedestrian!!!"};
  b.variadic = std::vector<int64_t>{1, 1};
  const std::string path = WriteFile("nested.arrow", testing::ipc::BuildFile({paths, agents}, {}, {b}));
  EXPECT_EQ(SchemaOf(path), "paths: fixed_size_list<utf8, 2>\nagents: list<struct<cls: utf8>>\n");
  auto values = ReadAllJson(path);
  ASSERT_TRUE(values.ok()) << values.status().ToString();
  EXPECT_EQ((*values)[0], (Strings{R"(["a.jpg","b.jpg"])", R"(["samples/CAM_BACK","d"])"}));
  EXPECT_EQ((*values)[1], (Strings{R"([{"cls":"car"}])", R"([{"cls":"truck"},{"cls":"pedestrian!!!"}])"}));
}

DictionarySpec Utf8Dictionary(int64_t id, bool delta, const std::vector<std::string>& words,
                              const std::string& validity = "") {
  DictionarySpec d{id, delta, {}};
  std::vector<int32_t> offsets{0};
  std::string data;
  for (const std::string& w : words) {
    data += w;
    offsets.push_back(static_cast<int32_t>(data.size()));
  }
  std::string raw(offsets.size() * 4, '\0');
  std::memcpy(raw.data(), offsets.data(), raw.size());
  int64_t nulls = 0;
  for (size_t i = 0; i < words.size() && !validity.empty(); ++i) nulls += !((validity[i / 8] >> (i % 8)) & 1);
  d.batch.length = static_cast<int64_t>(words.size());
  d.batch.nodes = {fb::FieldNode(d.batch.length, nulls)};
  d.batch.buffers = {validity, raw, data};
  return d;
}

FieldSpec DictField(const std::string& name, int64_t id, std::optional<std::pair<int, bool>> index) {
  FieldSpec f{name, fb::Type::Utf8};
  f.dictionary_id = id;
  f.index_type = index;
  return f;
}

// command: int8 indices into dictionary 7 = ["Keep_Straight", "Turn_Left", null]; the null entry
// makes its row null; the null row's index (99) is never looked up.
TEST(ForeignLayouts, DictionaryDecodesToPlainUtf8) {
  BatchSpec b;
  b.length = 5;
  b.nodes = {fb::FieldNode(5, 1)};
  b.buffers = {Bits({1, 1, 1, 1, 0}), Raw<int8_t>({1, 0, 2, 1, 99})};
  const std::string path = WriteFile(
      "dict.arrow", testing::ipc::BuildFile({DictField("command", 7, std::make_pair(8, true))},
                                            {Utf8Dictionary(7, false, {"Keep_Straight", "Turn_Left", ""},
                                                            Bits({1, 1, 0}))},
                                            {b}));
  EXPECT_EQ(SchemaOf(path), "command: utf8\n");
  auto values = ReadAllJson(path);
  ASSERT_TRUE(values.ok()) << values.status().ToString();
  EXPECT_EQ((*values)[0], (Strings{R"("Turn_Left")", R"("Keep_Straight")", "null", R"("Turn_Left")", "null"}));
  auto reader = ShardReader::Open(path);
  ASSERT_TRUE(reader.ok());
  auto batch = (*reader)->ReadBatch(0);
  ASSERT_TRUE(batch.ok());
  EXPECT_EQ(batch->columns[0].null_count, 2);
}

// Polars' categorical: uint32 indices into a Utf8View dictionary, here grown by a delta batch;
// a second column uses the format's default index type (int32) and two record batches.
TEST(ForeignLayouts, DeltaDictionaryOfViewsAndDefaultIndexType) {
  DictionarySpec views{0, false, {}};
  views.batch.length = 2;
  views.batch.nodes = {fb::FieldNode(2, 0)};
  views.batch.buffers = {"", InlineView("car") + RefView(18, "cons", 0, 0), "construction_truck"};
  views.batch.variadic = std::vector<int64_t>{1};
  BatchSpec b1;
  b1.length = 2;
  b1.nodes = {fb::FieldNode(2, 0), fb::FieldNode(2, 0)};
  b1.buffers = {"", Raw<uint32_t>({1, 2}), "", Raw<int32_t>({0, 0})};
  BatchSpec b2;
  b2.length = 1;
  b2.nodes = {fb::FieldNode(1, 0), fb::FieldNode(1, 0)};
  b2.buffers = {"", Raw<uint32_t>({0}), "", Raw<int32_t>({1})};
  DictionarySpec delta{0, true, {}};
  delta.batch.length = 1;
  delta.batch.nodes = {fb::FieldNode(1, 0)};
  delta.batch.buffers = {"", InlineView("bus")};
  delta.batch.variadic = std::vector<int64_t>{0};
  FieldSpec category{"category", fb::Type::Utf8View};
  category.dictionary_id = 0;
  category.index_type = std::make_pair(32, false);
  const std::string path = WriteFile(
      "delta.arrow",
      testing::ipc::BuildFile({category, DictField("word", 1, std::nullopt)},
                              {views, Utf8Dictionary(1, false, {"a", "bc"}), delta},
                              {b1, b2}));
  EXPECT_EQ(SchemaOf(path), "category: utf8\nword: utf8\n");
  auto values = ReadAllJson(path);
  ASSERT_TRUE(values.ok()) << values.status().ToString();
  EXPECT_EQ((*values)[0], (Strings{R"("construction_truck")", R"("bus")", R"("car")"}));
  EXPECT_EQ((*values)[1], (Strings{R"("a")", R"("a")", R"("bc")"}));
}

// Compressed views whose data buffer holds more than the views reach (a slice's whole buffer),
// with a true uncompressed length and with apache-arrow JS's compressed length in its place.
TEST(ForeignLayouts, CompressedViewBuffersLongerThanTheirViews) {
  BatchSpec b = ViewBatch();
  b.buffers[3] += std::string(5000, 'z');  // never referenced
  for (auto codec : {testing::ipc::BodyCodec::kZstd, testing::ipc::BodyCodec::kZstdJsLength}) {
    const std::string path = WriteFile("view_zstd.arrow", testing::ipc::BuildFile({FieldSpec{"token", fb::Type::Utf8View}},
                                                                                  {}, {b}, codec));
    auto values = ReadAllJson(path);
    ASSERT_TRUE(values.ok()) << values.status().ToString();
    EXPECT_EQ((*values)[0][2], R"("a string longer than twelve")");
    EXPECT_EQ((*values)[0][5], R"("thirteen byte")");
  }
}

// What `shard cat --out` does with another writer's file: the copy is in our own layout.
TEST(ForeignLayouts, CopiesAreWrittenInThePlainLayout) {
  const std::string in =
      WriteFile("copy_in.arrow", testing::ipc::BuildFile({FieldSpec{"token", fb::Type::Utf8View}}, {}, {ViewBatch()}));
  const std::string out = WriteFile("copy_out.arrow", "");
  ASSERT_TRUE(ConcatShards({in}, out, WriterOptions{}).ok());
  auto values = ReadAllJson(out);
  ASSERT_TRUE(values.ok()) << values.status().ToString();
  EXPECT_EQ((*values)[0][5], R"("thirteen byte")");
  auto reader = ShardReader::Open(out);
  ASSERT_TRUE(reader.ok());
  auto batch = (*reader)->ReadBatch(0);
  ASSERT_TRUE(batch.ok());
  EXPECT_TRUE(batch->owned.empty()) << "our own files are read zero-copy: the copy is plain utf8";
}

// --- refusals: each names the file, the column and the row ---

Status ReadError(const std::string& name, const std::string& bytes, ReaderOptions options = {true}) {
  const std::string path = WriteFile(name, bytes);
  auto values = ReadAllJson(path, options);
  if (values.ok()) return Status::Ok();
  EXPECT_NE(values.status().message().find(path), std::string::npos) << values.status().message();
  return values.status();
}

void ExpectError(const Status& st, const std::string& part) {
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find(part), std::string::npos) << st.message();
}

TEST(ForeignLayouts, BadViewsAreRefusedNamingColumnAndRow) {
  const std::vector<FieldSpec> token{FieldSpec{"token", fb::Type::Utf8View}};
  ExpectError(ReadError("v_index.arrow", testing::ipc::BuildFile(token, {}, {ViewBatch(RefView(13, "thir", 2, 0))})),
              "column 'token': row 5: view names data buffer 2, the batch has 2");
  ExpectError(ReadError("v_off.arrow", testing::ipc::BuildFile(token, {}, {ViewBatch(RefView(13, "thir", 0, 1))})),
              "column 'token': row 5: view [1, +13) lies outside the 13-byte data buffer 0");
  ExpectError(ReadError("v_neg.arrow", testing::ipc::BuildFile(token, {}, {ViewBatch(RefView(-5, "thir", 0, 0))})),
              "column 'token': row 5: view length -5 is negative");
  ExpectError(ReadError("v_len.arrow", testing::ipc::BuildFile(token, {}, {ViewBatch(RefView(0x7fffffff, "thir", 0, 0))})),
              "column 'token': row 5: view [0, +2147483647) lies outside");
  // The prefix is checked by full validation (`shard validate`) only.
  const std::string prefix = testing::ipc::BuildFile(token, {}, {ViewBatch(RefView(13, "THIR", 0, 0))});
  ExpectError(ReadError("v_prefix.arrow", prefix), "column 'token': row 5: view prefix differs");
  EXPECT_TRUE(ReadError("v_prefix2.arrow", prefix, ReaderOptions{}).ok());
  BatchSpec no_counts = ViewBatch();
  no_counts.variadic.reset();
  ExpectError(ReadError("v_counts.arrow", testing::ipc::BuildFile(token, {}, {no_counts})),
              "record batch 0: has 0 variadic buffer counts, the schema has 1 columns stored as views");
  BatchSpec too_many = ViewBatch();
  too_many.variadic = std::vector<int64_t>{3};
  ExpectError(ReadError("v_counts3.arrow", testing::ipc::BuildFile(token, {}, {too_many})),
              "has 1 field nodes and 4 buffers, the schema needs 1 and 5");
  BatchSpec short_views = ViewBatch();
  short_views.buffers[1].resize(80);
  ExpectError(ReadError("v_short.arrow", testing::ipc::BuildFile(token, {}, {short_views})),
              "column 'token': views buffer holds 80 bytes, 6 rows need 96");
}

TEST(ForeignLayouts, InvalidUtf8InViewsAndDictionariesIsRefused) {
  BatchSpec b = ViewBatch();
  b.buffers[2][3] = '\xff';  // "thi\xffteen byte": row 5
  ExpectError(ReadError("v_utf8.arrow", testing::ipc::BuildFile({FieldSpec{"token", fb::Type::Utf8View}}, {}, {b}),
                        ReaderOptions{false, true}),
              "column 'token': row 5 is not valid UTF-8");
  BatchSpec d;
  d.length = 2;
  d.nodes = {fb::FieldNode(2, 0)};
  d.buffers = {"", Raw<int8_t>({0, 1})};
  ExpectError(ReadError("d_utf8.arrow",
                        testing::ipc::BuildFile({DictField("command", 3, std::make_pair(8, true))},
                                                {Utf8Dictionary(3, false, {"ok", "\xc3"})}, {d}),
                        ReaderOptions{false, true}),
              "record batch 0: column 'command': row 1 is not valid UTF-8");
}

BatchSpec LargeUtf8Batch(std::string offsets, std::string data = "abcde") {
  BatchSpec b;
  b.length = 2;
  b.nodes = {fb::FieldNode(2, 0)};
  b.buffers = {"", std::move(offsets), std::move(data)};
  return b;
}

TEST(ForeignLayouts, BadLargeOffsetsAreRefusedNamingColumnAndRow) {
  const std::vector<FieldSpec> name{FieldSpec{"name", fb::Type::LargeUtf8}};
  auto file = [&](std::string offsets) { return testing::ipc::BuildFile(name, {}, {LargeUtf8Batch(std::move(offsets))}); };
  ExpectError(ReadError("l_big.arrow", file(Raw<int64_t>({0, 2, 3000000000}))),
              "column 'name': row 1: 64-bit offset 3000000000 passes 2^31 - 1");
  ExpectError(ReadError("l_dec.arrow", file(Raw<int64_t>({0, 4, 3}))), "column 'name': row 1: offsets decrease (4 -> 3)");
  ExpectError(ReadError("l_neg.arrow", file(Raw<int64_t>({-1, 4, 5}))), "column 'name': first offset is negative (-1)");
  ExpectError(ReadError("l_end.arrow", file(Raw<int64_t>({0, 4, 9}))),
              "column 'name': last offset 9 passes the end of the 5-byte data buffer");
  ExpectError(ReadError("l_short.arrow", file(Raw<int64_t>({0, 4}))),
              "column 'name': 64-bit offsets buffer holds 16 bytes, 2 rows need 24");
  FieldSpec ids{"ids", fb::Type::LargeList, {FieldSpec{"item", fb::Type::Int}}};
  BatchSpec b;
  b.length = 1;
  b.nodes = {fb::FieldNode(1, 0), fb::FieldNode(2, 0)};
  b.buffers = {"", Raw<int64_t>({0, 3}), "", Raw<int32_t>({1, 2})};
  ExpectError(ReadError("l_list.arrow", testing::ipc::BuildFile({ids}, {}, {b})),
              "column 'ids': last offset 3 passes the end of the 2-item array");
}

TEST(ForeignLayouts, BadDictionariesAreRefused) {
  const std::vector<FieldSpec> command{DictField("command", 7, std::make_pair(8, true))};
  BatchSpec b;
  b.length = 3;
  b.nodes = {fb::FieldNode(3, 0)};
  b.buffers = {"", Raw<int8_t>({0, 5, 1})};
  const DictionarySpec words = Utf8Dictionary(7, false, {"a", "b", "c"});
  ExpectError(ReadError("d_range.arrow", testing::ipc::BuildFile(command, {words}, {b})),
              "record batch 0: column 'command': row 1: dictionary index 5 is out of range (dictionary 7 has 3 entries)");
  b.buffers[1] = Raw<int8_t>({0, 1, -2});
  ExpectError(ReadError("d_neg.arrow", testing::ipc::BuildFile(command, {words}, {b})),
              "row 2: dictionary index -2 is out of range");
  FieldSpec u64 = DictField("command", 7, std::make_pair(64, false));
  BatchSpec b64 = b;
  b64.buffers[1] = Raw<uint64_t>({0, 18446744073709551615ull, 1});
  ExpectError(ReadError("d_u64.arrow", testing::ipc::BuildFile({u64}, {words}, {b64})),
              "row 1: dictionary index 18446744073709551615 is out of range");
  b.buffers[1] = Raw<int8_t>({0, 1, 2});
  ExpectError(ReadError("d_none.arrow", testing::ipc::BuildFile(command, {}, {b})),
              "column 'command': the file has no dictionary batch with id 7");
  ExpectError(ReadError("d_twice.arrow", testing::ipc::BuildFile(command, {words, words}, {b})),
              "dictionary batch 1: dictionary 7 is given again without isDelta");
  ExpectError(ReadError("d_orphan.arrow", testing::ipc::BuildFile(command, {words, Utf8Dictionary(8, false, {"x"})}, {b})),
              "dictionary batch 1: dictionary id 8 belongs to no column");
  DictionarySpec broken = words;
  broken.batch.buffers[1] = Raw<int32_t>({0, 1, 9, 3});
  ExpectError(ReadError("d_broken.arrow", testing::ipc::BuildFile(command, {broken}, {b})),
              "dictionary batch 0 (id 7): column 'command': offsets decrease at row 2 (9 -> 3)");
  FieldSpec ints{"n", fb::Type::Int};
  ints.dictionary_id = 2;
  ExpectError(ReadError("d_int.arrow", testing::ipc::BuildFile({ints}, {}, {})),
              "column 'n' is a dictionary-encoded int32; navidrive reads dictionary-encoded utf8 and binary only");
}

}  // namespace
}  // namespace navidrive::shard
