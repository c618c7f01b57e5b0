// Driver tests: expected values come from hand-made shards and hand-written strings, not from
// the code under test. Training tests use a few-example fixture and the tiny preset.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "driver/consensus.h"
#include "driver/dataset.h"
#include "driver/driver.h"
#include "driver/grammar.h"
#include "driver/tfevents.h"
#include "driver/tokenizer.h"
#include "shard/declared.h"
#include "shard/reader.h"
#include "shard/writer.h"
#include "util/file.h"

namespace navidrive::driver {
namespace {

using namespace navidrive::shard;
namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const auto dir = fs::temp_directory_path() / ("navidrive_driver_test_" + std::to_string(::getpid())) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

struct Row {
  std::string token;
  double speed;
  std::string command;
  std::string reason;
  double yaw_rate = 0.0;
};

// Straight-line futures at each row's speed with a lateral offset per command, so targets differ.
std::vector<double> FutureOf(const Row& r, int index) {
  std::vector<double> wp;
  const double lateral = r.command == "Slight_Left" ? 0.25 : r.command == "Slight_Right" ? -0.25 : 0.0;
  for (int i = 0; i < 12; ++i) wp.insert(wp.end(), {r.speed * 0.5 * (i + 1), lateral * (i + 1) + 0.01 * index, 0.0});
  return wp;
}

void WriteShards(const fs::path& dir, const std::vector<Row>& rows, bool images = false,
                 const std::vector<std::string>& command_tokens = {}) {
  const DeclaredSchema* clips = FindDeclaredSchema("clips").value();
  Schema schema = clips->ToSchema();
  if (images) schema.fields.push_back({"image_paths", DataType::FixedSizeList(DataType::Utf8(), 6, true), false, {}});
  clips->BaseMetadata("driver_test").StampOnto(&schema);
  auto w = ShardWriter::Open((dir / "clips.arrow").string(), schema).value();
  for (size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    ASSERT_TRUE(w->column<StringBuilder>("token").Append(r.token).ok());
    ASSERT_TRUE(w->column<StringBuilder>("scene_name").Append("scene-" + std::to_string(i % 2)).ok());
    w->column<NumericBuilder<int64_t>>("timestamp_us").Append(static_cast<int64_t>(i));
    std::vector<double> past;
    for (int k = 0; k < 4; ++k) past.insert(past.end(), {-r.speed * 0.5 * (4 - k), 0.0, 0.0});
    w->column<FixedSizeListBuilder>("wp_past").AppendValues(past.data());
    const std::vector<double> fut = FutureOf(r, static_cast<int>(i));
    w->column<FixedSizeListBuilder>("wp_future").AppendValues(fut.data());
    w->column<NumericBuilder<double>>("speed_mps").Append(r.speed);
    const double accel[2] = {0.0, 0.0};
    w->column<FixedSizeListBuilder>("accel_mps2").AppendValues(accel);
    w->column<NumericBuilder<double>>("yaw_rate_rps").Append(r.yaw_rate);
    ASSERT_TRUE(w->column<StringBuilder>("ego_state_source").Append("synthetic").ok());
    if (images) {
      auto& l = w->column<FixedSizeListBuilder>("image_paths");
      l.Append();
      for (int c = 0; c < 6; ++c) ASSERT_TRUE(l.child_as<StringBuilder>().Append(c == 3 ? "front_" + std::to_string(i) + ".ppm" : "x").ok());
    }
    ASSERT_TRUE(w->EndRows().ok());
  }
  ASSERT_TRUE(w->Finish().ok());
  for (const char* kind : {"commands", "reasons"}) {
    const DeclaredSchema* d = FindDeclaredSchema(kind).value();
    Schema s = d->ToSchema();
    d->BaseMetadata("driver_test").StampOnto(&s);
    auto cw = ShardWriter::Open((dir / (std::string(kind) + ".arrow")).string(), s).value();
    for (size_t i = 0; i < rows.size(); ++i) {
      const std::string tok = command_tokens.empty() ? rows[i].token : command_tokens[i];
      ASSERT_TRUE(cw->column<StringBuilder>("token").Append(tok).ok());
      if (std::string(kind) == "commands") {
        ASSERT_TRUE(cw->column<StringBuilder>("command").Append(rows[i].command).ok());
      } else {
        ASSERT_TRUE(cw->column<StringBuilder>("text").Append(rows[i].reason).ok());
      }
      ASSERT_TRUE(cw->EndRows().ok());
    }
    ASSERT_TRUE(cw->Finish().ok());
  }
  if (images) {
    for (size_t i = 0; i < rows.size(); ++i) {
      std::ofstream f(dir / ("front_" + std::to_string(i) + ".ppm"), std::ios::binary);
      f << "P6\n32 16\n255\n";
      for (int p = 0; p < 32 * 16; ++p) f.put(static_cast<char>(i * 40)).put(static_cast<char>(p % 256)).put(static_cast<char>(100));
    }
  }
}

std::vector<double> WaypointValues(const std::string& path) {
  auto reader = ShardReader::Open(path).value();
  auto batch = reader->ReadBatch(0).value();
  auto list = AsList(batch.column(reader->ColumnIndex("waypoints").value())).value();
  auto xy = AsFlatFixedSizeList<double>(*list.child, 24).value();
  return std::vector<double>(xy.values, xy.values + xy.length);
}

std::vector<Row> FourRows() {
  return {{"tok-a", 2.0, "Keep_Straight", "Perception: clear road. Action: keep lane."},
          {"tok-b", 5.0, "Slight_Left", "Perception: a bend to the left. Action: steer left."},
          {"tok-c", 8.0, "Slight_Right", "Perception: a bend to the right. Action: steer right."},
          {"tok-d", 3.0, "Keep_Straight", "Perception: traffic ahead. Action: follow."}};
}

ShardPaths PathsIn(const fs::path& dir) {
  ShardPaths p;
  p.clips = (dir / "clips.arrow").string();
  p.commands = (dir / "commands.arrow").string();
  p.reasons = (dir / "reasons.arrow").string();
  p.dataroot = dir.string();
  return p;
}

TrainOptions TinyTrain(const fs::path& data, const fs::path& out) {
  TrainOptions o;
  o.train = PathsIn(data);
  o.model = PresetConfig("tiny").value();
  o.out_dir = out.string();
  o.epochs = 2;
  o.grad_accum = 2;
  o.batch_size = 2;
  o.threads = 1;
  return o;
}

// A TensorBoard event file read back here, apart from the writer: TFRecord framing (both masked
// CRC-32C checked with a bit-at-a-time CRC-32C of the test's own, reflected polynomial 0x82F63B78)
// and the Event / Summary / Value protobuf fields decoded by hand.
uint32_t TestMaskedCrc32c(std::string_view data) {
  uint32_t crc = 0xFFFFFFFFu;
  for (unsigned char c : data) {
    crc ^= c;
    for (int b = 0; b < 8; ++b) crc = (crc >> 1) ^ (0x82F63B78u & (0u - (crc & 1u)));
  }
  crc ^= 0xFFFFFFFFu;
  return ((crc >> 15) | (crc << 17)) + 0xa282ead8u;
}

struct ReadScalar {
  std::string tag;
  int64_t step = 0;
  float value = 0;
};
std::vector<ReadScalar> ReadEventFile(const fs::path& path, std::string* file_version) {
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto u32 = [&](size_t at) {
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(static_cast<unsigned char>(bytes[at + i])) << (8 * i);
    return v;
  };
  auto varint = [](std::string_view b, size_t* at) {
    uint64_t v = 0;
    for (int shift = 0;; shift += 7) {
      const auto c = static_cast<unsigned char>(b[(*at)++]);
      v |= static_cast<uint64_t>(c & 0x7f) << shift;
      if (!(c & 0x80)) return v;
    }
  };
  // fields of one message: number -> (wire type, payload or fixed bits / varint in `num`)
  struct Field {
    int number, wire;
    std::string_view bytes;
    uint64_t num = 0;
  };
  auto fields = [&](std::string_view m) {
    std::vector<Field> out;
    for (size_t at = 0; at < m.size();) {
      const uint64_t key = varint(m, &at);
      Field f{static_cast<int>(key >> 3), static_cast<int>(key & 7), {}};
      if (f.wire == 0) {
        f.num = varint(m, &at);
      } else if (f.wire == 1 || f.wire == 5) {
        const int n = f.wire == 1 ? 8 : 4;
        for (int i = 0; i < n; ++i) f.num |= static_cast<uint64_t>(static_cast<unsigned char>(m[at + i])) << (8 * i);
        at += n;
      } else {
        const uint64_t len = varint(m, &at);
        f.bytes = m.substr(at, len);
        at += len;
      }
      out.push_back(f);
    }
    return out;
  };
  std::vector<ReadScalar> out;
  for (size_t at = 0; at < bytes.size();) {
    EXPECT_LE(at + 12, bytes.size());
    const std::string_view len_bytes(bytes.data() + at, 8);
    uint64_t len = 0;
    for (int i = 0; i < 8; ++i) len |= static_cast<uint64_t>(static_cast<unsigned char>(bytes[at + i])) << (8 * i);
    EXPECT_EQ(u32(at + 8), TestMaskedCrc32c(len_bytes)) << "length CRC at byte " << at;
    const std::string_view data(bytes.data() + at + 12, len);
    EXPECT_EQ(u32(at + 12 + len), TestMaskedCrc32c(data)) << "data CRC at byte " << at;
    at += 12 + len + 4;
    ReadScalar r;
    bool scalar = false;
    for (const Field& f : fields(data)) {
      if (f.number == 2 && f.wire == 0) r.step = static_cast<int64_t>(f.num);
      if (f.number == 3 && f.wire == 2) *file_version = std::string(f.bytes);
      if (f.number != 5 || f.wire != 2) continue;
      for (const Field& v : fields(f.bytes)) {  // Summary.value
        for (const Field& x : fields(v.bytes)) {
          if (x.number == 1) r.tag = std::string(x.bytes);
          if (x.number == 2 && x.wire == 5) {
            const auto bits = static_cast<uint32_t>(x.num);
            std::memcpy(&r.value, &bits, 4);
            scalar = true;
          }
        }
      }
    }
    if (scalar) out.push_back(r);
  }
  return out;
}

TEST(TfEvents, Crc32cCheckValueMaskAndWireFormat) {
  EXPECT_EQ(Crc32c("123456789"), 0xE3069283u);  // the CRC-32C catalogue's check value
  EXPECT_EQ(Crc32c(""), 0u);
  EXPECT_EQ(MaskedCrc32c("123456789"), 0xc78ab0e5u);  // ((c >> 15) | (c << 17)) + 0xa282ead8, by hand
  EXPECT_EQ(TestMaskedCrc32c("123456789"), 0xc78ab0e5u);  // the test's own CRC agrees
  // Event{wall_time: 0 (field 1, fixed64), step: 3 (2, varint), summary (5): Summary{value (1):
  // Value{tag (1): "a", simple_value (2, fixed32): 1.5f = 0x3fc00000}}}
  const std::string value = std::string("\x0a\x01" "a" "\x15\x00\x00\xc0\x3f", 8);
  const std::string summary = std::string("\x0a\x08", 2) + value;
  const std::string event = std::string("\x09\0\0\0\0\0\0\0\0\x10\x03\x2a\x0a", 13) + summary;
  EXPECT_EQ(ScalarEvent(0.0, 3, "a", 1.5f), event);
  EXPECT_EQ(FileVersionEvent(0.0), std::string("\x09\0\0\0\0\0\0\0\0\x1a\x0d" "brain.Event:2", 24));
  // TFRecord: length 13 as uint64, its masked CRC, the data, the data's masked CRC.
  const std::string rec = TfRecord(event);
  ASSERT_EQ(rec.size(), 8 + 4 + event.size() + 4);
  EXPECT_EQ(rec.substr(0, 8), std::string("\x17\0\0\0\0\0\0\0", 8));  // 23 bytes
  EXPECT_EQ(rec.substr(12, event.size()), event);
}

TEST(TfEvents, MetricsCsvRowsAndBadRows) {
  auto s = ScalarsOfMetricsCsv("epoch,step,kind,lr,loss,target_tokens,tokens_per_s\n1,0,train,0.001,2.5,10,500.0\n"
                               "1,1,train,0.002,2.25,10,\n1,2,val,,2.125,,\n");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ(s->size(), 6u);
  const std::vector<std::string> tags = {"train/loss", "train/lr", "train/tokens_per_s", "train/loss", "train/lr",
                                         "val/loss"};
  const std::vector<float> values = {2.5f, 0.001f, 500.0f, 2.25f, 0.002f, 2.125f};
  const std::vector<int64_t> steps = {0, 0, 0, 1, 1, 2};
  const std::vector<int> rows = {0, 0, 0, 1, 1, 2};
  for (size_t i = 0; i < 6; ++i) {
    EXPECT_EQ((*s)[i].tag, tags[i]);
    EXPECT_EQ((*s)[i].value, values[i]);
    EXPECT_EQ((*s)[i].step, steps[i]);
    EXPECT_EQ((*s)[i].row, rows[i]);
  }
  auto bad = ScalarsOfMetricsCsv("epoch,step,kind,lr,loss,target_tokens,tokens_per_s\n1,0,train,0.1,nan-ish,1,\n");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().ToString().find("line 2: train/loss is not a number"), std::string::npos)
      << bad.status().ToString();
  EXPECT_FALSE(ScalarsOfMetricsCsv("1,0,test,0.1,1,1,\n").ok());
  EXPECT_FALSE(ScalarsOfMetricsCsv("1,0,train,0.1,1\n").ok());
}

// ---- tokenizer ----

TEST(Tokenizer, DeterministicRoundTripAndDigitsStaySingle) {
  const std::vector<std::string> corpus = {"the road ahead is clear, the car keeps its lane",
                                           "(12.34, -0.56), (13.00, 0.25)", "the the the road road"};
  auto a = Tokenizer::Train(corpus, 300, NumberTokens::kDigits).value();
  auto b = Tokenizer::Train(corpus, 300, NumberTokens::kDigits).value();
  EXPECT_EQ(a.ToJson(), b.ToJson());
  EXPECT_GT(a.vocab_size(), 260);
  const std::string text = "the road (12.34, -0.56) ahead\nünïcode";
  EXPECT_EQ(a.Decode(a.Encode(text)), text);
  // "12.34" is 5 tokens: every digit and the point alone.
  EXPECT_EQ(a.Encode("12.34").size(), 5u);
  auto c = Tokenizer::FromJson(a.ToJson()).value();
  EXPECT_EQ(c.Encode(text), a.Encode(text));
  EXPECT_FALSE(Tokenizer::FromJson("{\"type\": \"other\"}").ok());
  EXPECT_FALSE(Tokenizer::FromJson(R"({"type":"navidrive-byte-bpe","merges":[[999,5]],"vocab_size":261})").ok());
  // a tokenizer saved before the "numbers" key existed reads as digits
  auto old = Tokenizer::FromJson(R"({"type":"navidrive-byte-bpe","merges":[],"vocab_size":260})");
  ASSERT_TRUE(old.ok());
  EXPECT_EQ(old->numbers(), NumberTokens::kDigits);
  EXPECT_EQ(old->Encode("12.34").size(), 5u);
}

TEST(Tokenizer, NumberPiecesSpellWholeMetersThenCentimeters) {
  const std::vector<std::string> corpus = {"the road ahead is clear, the car keeps its lane",
                                           "(12.34, -0.56), (13.00, 0.25)", "speed 4.20 m/s.\n"};
  EXPECT_FALSE(Tokenizer::Train(corpus, 400, NumberTokens::kPieces).ok());  // below 260 + 200
  auto a = Tokenizer::Train(corpus, 520, NumberTokens::kPieces).value();
  EXPECT_EQ(a.ToJson(), Tokenizer::Train(corpus, 520, NumberTokens::kPieces).value().ToJson());
  EXPECT_EQ(a.numbers(), NumberTokens::kPieces);
  auto pieces = [&](std::string_view text) {
    std::vector<std::string> out;
    for (int id : a.Encode(text)) out.push_back(a.Piece(id));
    return out;
  };
  // every value written with 2 decimals below 100 m is an integer piece and a fraction piece,
  // including ones the corpus never had
  for (int cm = 0; cm < 10000; cm += 7) {
    const std::string v = fmt::format("{}.{:02d}", cm / 100, cm % 100);
    const auto p = pieces(v);
    ASSERT_EQ(p.size(), 2u) << v;
    EXPECT_EQ(p[0], std::to_string(cm / 100));
    EXPECT_EQ(p[1], fmt::format(".{:02d}", cm % 100));
  }
  std::vector<std::string> numeric;
  for (const std::string& p : pieces("(12.34, -0.56)")) {
    if (p.find_first_of("0123456789") != std::string::npos) numeric.push_back(p);
  }
  EXPECT_EQ(numeric, (std::vector<std::string>{"12", ".34", "0", ".56"}));
  // a sentence's full stop is not a fraction; 3-digit integers and 3-decimal fractions still round-trip
  const std::string text = "speed 4.20 m/s.\n(123.45, -0.012) ahead.";
  EXPECT_EQ(a.Decode(a.Encode(text)), text);
  EXPECT_EQ(pieces("4.20."), (std::vector<std::string>{"4", ".20", "."}));
  auto b = Tokenizer::FromJson(a.ToJson());
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_EQ(b->Encode(text), a.Encode(text));
  // a pieces tokenizer whose fixed merges were altered is refused
  nlohmann::json bad = nlohmann::json::parse(a.ToJson());
  std::swap(bad["merges"][0], bad["merges"][1]);  // ".1" made before ".0": still valid ids
  EXPECT_FALSE(Tokenizer::FromJson(bad.dump()).ok());
}

// ---- grammar ----

TEST(Grammar, AcceptsTheTargetFormatOnly) {
  const std::string good =
      "(1.00, 0.00), (2.00, 0.10), (3.00, -0.20), (4.00, 0.30), (5.00, 0.40), (6.00, 0.50), (7.00, 0.60), "
      "(8.00, 0.70), (9.00, 0.80), (10.00, 0.90), (11.00, 1.00), (123.45, -1.10)";
  auto p = ParsePairs(good);
  ASSERT_TRUE(p.has_value());
  EXPECT_DOUBLE_EQ((*p)[0], 1.0);
  EXPECT_DOUBLE_EQ((*p)[5], -0.2);
  EXPECT_DOUBLE_EQ((*p)[22], 123.45);
  EXPECT_DOUBLE_EQ((*p)[23], -1.1);
  EXPECT_FALSE(ParsePairs(good.substr(0, good.size() - 16)).has_value());  // 11 pairs
  EXPECT_FALSE(ParsePairs(good + ", (1.00, 2.00)").has_value());           // 13 pairs
  EXPECT_FALSE(ParsePairs("(1.0, 0.00)" + good.substr(12)).has_value());    // one decimal
  EXPECT_FALSE(ParsePairs("(1234.00, 0.00)" + good.substr(12)).has_value());
  EXPECT_FALSE(ParsePairs("(01.00, 0.00)" + good.substr(12)).has_value());   // leading zero
  EXPECT_FALSE(ParsePairs("(1.00, -00.00)" + good.substr(12)).has_value());
  EXPECT_TRUE(ParsePairs("(100.00, -0.05)" + good.substr(12)).has_value());
  // actions: kappa with 3 decimals
  std::string act;
  for (int i = 0; i < 12; ++i) act += std::string(i ? ", " : "") + "(0.50, -0.012)";
  EXPECT_TRUE(ParsePairs(act, 2, 3).has_value());
  EXPECT_FALSE(ParsePairs(act, 2, 2).has_value());
  double wp[36] = {};
  for (int i = 0; i < 12; ++i) wp[3 * i] = 1.005 * (i + 1), wp[3 * i + 1] = -0.0001;
  const std::string formatted = FormatWaypointTarget(wp);
  EXPECT_EQ(formatted.substr(0, 14), "(1.00, 0.00), ");  // 1.005 prints as 1.00 (binary 1.00499..), -0.00 as 0.00
  EXPECT_TRUE(ParsePairs(formatted).has_value());
}

// ---- consensus ----

TEST(Consensus, MedianThenClusterMeansLargestFirst) {
  // seven constant-offset trajectories: x = 0, 0.2, 0.6, 1 (one mode), 10, 10.4 (another) and a
  // wild 300, y = 1
  auto shifted = [](double x) {
    Pairs p{};
    for (int i = 0; i < 12; ++i) p[2 * i] = x + i, p[2 * i + 1] = 1;
    return p;
  };
  const std::vector<Pairs> s = {shifted(0),  shifted(10),  shifted(0.2), shifted(300),
                                shifted(0.6), shifted(10.4), shifted(1)};
  EXPECT_NEAR(MeanPairDistance(s[0], s[5]), 10.4, 1e-12);
  const auto c = ConsensusCandidates(s, 3);
  ASSERT_EQ(c.size(), 3u);
  // by hand: the median 1 (the mean, 46.03, would follow the 300); seeds 300 (farthest from 1),
  // then 10.4 (farthest from {1, 300}); 0..1 stay with the median, 10 and 10.4 make 10.2 (two
  // samples) and 300 is alone: 10.2 before 300
  for (int i = 0; i < 12; ++i) {
    EXPECT_NEAR(c[0][2 * i], 1 + i, 1e-12);
    EXPECT_NEAR(c[1][2 * i], 10.2 + i, 1e-12);
    EXPECT_NEAR(c[2][2 * i], 300 + i, 1e-12);
    EXPECT_NEAR(c[1][2 * i + 1], 1.0, 1e-12);
  }
  EXPECT_EQ(ConsensusCandidates(s, 12).size(), 8u);  // the median and no more clusters than samples
  EXPECT_EQ(ConsensusCandidates(s, 1).size(), 1u);
  EXPECT_TRUE(ConsensusCandidates({}, 6).empty());
  // an even count: the mean of the two middle values
  const auto two = ConsensusCandidates({shifted(0), shifted(1), shifted(3), shifted(7)}, 1);
  EXPECT_NEAR(two[0][0], 2.0, 1e-12);
  EXPECT_NEAR(two[0][22], 13.0, 1e-12);
}

// Candidate 0 is a center of the k-means, so the samples near it are its own and the two other
// candidates go to the outer modes. Offsets 0, 0.2 | 5, 5.2, 5.4 | 10, 10.6; by hand: median
// 5.2; seeds the sample farthest from it (10.6), then the one farthest from {5.2, 10.6} (0); 5..5.4
// stay with the median, so the centers become 10.3 and 0.1, two samples each (tie: seeded first).
TEST(Consensus, MedianIsAFixedCenter) {
  auto shifted = [](double x) {
    Pairs p{};
    for (int i = 0; i < 12; ++i) p[2 * i] = x + 2 * i, p[2 * i + 1] = -x;
    return p;
  };
  const std::vector<Pairs> s = {shifted(0),   shifted(0.2), shifted(5),   shifted(5.2),
                                shifted(5.4), shifted(10),  shifted(10.6)};
  const auto c = ConsensusCandidates(s, 3);
  ASSERT_EQ(c.size(), 3u);
  for (int i = 0; i < 12; ++i) {
    EXPECT_NEAR(c[0][2 * i], 5.2 + 2 * i, 1e-12);
    EXPECT_NEAR(c[1][2 * i], 10.3 + 2 * i, 1e-12);
    EXPECT_NEAR(c[2][2 * i], 0.1 + 2 * i, 1e-12);
    EXPECT_NEAR(c[2][2 * i + 1], -0.1, 1e-12);
  }
}

// Risk selection against the clusters, by hand. p(a, b): x = a at waypoints 1..6 and b at 7..12,
// y = 0, so ADE = (|da| + |db|) / 2 and the at-time charge (waypoints 2, 4, 6) = |da|. Samples
// s0 p(2,20), s1 p(0,10), s2 p(0,10), s3 p(6,10), s4 p(6,0): the median is p(2,10); ADE to it
// 5, 1, 1, 2, 7, so the k-means seeds s4, and nothing else joins it: the clusters give p(6,0).
// Charges with {median, p(6,0)}: s4 may not match the cluster of itself alone, so everyone
// takes the median: 0 + 2 + 2 + 4 + 4 = 12, 2.4 per sample. With {median, s3 = p(6,10)}: s4
// finds s3 nearer (ADE 5) than the median (7) and pays 0, s3 may not match itself and pays 4:
// 0 + 2 + 2 + 4 + 0 = 8, 1.6 — the lowest (s1 or s2: 2.0, s0 or s4: 2.4), and no swap improves it.
TEST(Consensus, RiskSelectionByHand) {
  auto p = [](double a, double b) {
    Pairs t{};
    for (int i = 0; i < 12; ++i) t[2 * i] = i < 6 ? a : b;
    return t;
  };
  const std::vector<Pairs> s = {p(2, 20), p(0, 10), p(0, 10), p(6, 10), p(6, 0)};
  EXPECT_NEAR(AtTimeError(s[0], s[3]), 4.0, 1e-12);
  const auto clusters = ConsensusCandidates(s, 2);
  ASSERT_EQ(clusters.size(), 2u);
  EXPECT_EQ(clusters[0], p(2, 10));
  EXPECT_EQ(clusters[1], p(6, 0));
  const auto risk = RiskCandidates(s, 2);
  ASSERT_EQ(risk.size(), 2u);
  EXPECT_EQ(risk[0], p(2, 10));
  EXPECT_EQ(risk[1], p(6, 10));
  // distances and charges are taken between to_xy(pairs). Dropping the b half makes ADE = |da| / 2
  // and s3, s4 both 6: {median, p(6,0)} now serves s3 at 0 (s4 may not match its own cluster
  // and pays 4): 0 + 2 + 2 + 0 + 4 = 8, 1.6; s3's entry (s3 pays 4, s4 0) and s4's (s4 pays 4,
  // s3 0) tie at 1.6, s1 / s2 give 2.0, s0 2.4; the tie goes to the lowest entry, the cluster.
  auto front = [](const Pairs& t) {
    Pairs f = t;
    for (int i = 6; i < 12; ++i) f[2 * i] = 0;
    return f;
  };
  const auto front_risk = RiskCandidates(s, 2, front);
  ASSERT_EQ(front_risk.size(), 2u);
  EXPECT_EQ(front_risk[1], p(6, 0));
  // (Refined, {p(2, 10), p(6, 10)} stays: s3 and s4 pick p(6, 10), and their first 3 s agree.)
  // a lone wild sample serves nothing but itself. Offsets 0, 1, 2, 3, 20 (ADE = charge = the
  // offset difference): the median 2, the clusters' second candidate the 20 alone. Were a sample
  // allowed to match itself, {2, 20} would charge 2 + 1 + 0 + 1 + 0 = 4 and win. Barred, the 20
  // pays at least 17 whatever is chosen; with 1 as the second candidate the samples pay 1 (to
  // it), 1 (to the median, itself barred), 0, 1, 18: 21; with 3, 2 + 1 + 0 + 1 + 17 = 21 too;
  // with any other entry, 22: 1 wins the tie, placed before 3 in the pool. Refined: samples 0
  // and 1 pick it, so its first 3 s move to their geometric median, offset 0.5 (any point between
  // two is one; the iteration starts at their midpoint and stays).
  auto shifted = [](double x) {
    Pairs t{};
    for (int i = 0; i < 12; ++i) t[2 * i] = x + i;
    return t;
  };
  const std::vector<Pairs> wild = {shifted(0), shifted(1), shifted(2), shifted(3), shifted(20)};
  EXPECT_EQ(ConsensusCandidates(wild, 2)[1], shifted(20));
  const auto barred = RiskCandidates(wild, 2);
  ASSERT_EQ(barred.size(), 2u);
  EXPECT_EQ(barred[0], shifted(2));
  for (int i = 0; i < 12; ++i) {
    EXPECT_NEAR(barred[1][2 * i], (i < kRefinedWaypoints ? 0.5 : 1.0) + i, 1e-9) << i;
    EXPECT_EQ(barred[1][2 * i + 1], 0.0);
  }
  EXPECT_EQ(RiskCandidates(s, 1).size(), 1u);
  EXPECT_TRUE(RiskCandidates({}, 6).empty());
  EXPECT_EQ(*ParseSelection("risk"), Selection::kRisk);
  EXPECT_EQ(*ParseSelection("clusters"), Selection::kClusters);
  EXPECT_FALSE(ParseSelection("kmeans").ok());
}

TEST(Consensus, GeometricMedianByHand) {
  // An equilateral triangle: the Fermat point, its centre (1, sqrt(3) / 3); the iteration starts
  // at the coordinate-wise median (1, 0) and has to walk there.
  const auto c = GeometricMedian({{0, 0}, {2, 0}, {1, std::sqrt(3.0)}});
  EXPECT_NEAR(c[0], 1.0, 1e-6);
  EXPECT_NEAR(c[1], std::sqrt(3.0) / 3, 1e-6);
  // Collinear points: the middle one, whatever the outlier's distance (a mean would follow it).
  const auto m = GeometricMedian({{0, 0}, {0, 1}, {0, 50}});
  EXPECT_NEAR(m[0], 0.0, 1e-6);
  EXPECT_NEAR(m[1], 1.0, 1e-6);
  EXPECT_EQ(GeometricMedian({}), (std::array<double, 2>{0, 0}));
}

TEST(Consensus, RefineNearTermByHand) {
  // Candidates along x = 0 (candidate 0), 10 and 20 at every waypoint. Samples: three at x = 10
  // whose first 3 s sit at y = 0, 1 and 5 (they pick candidate 1: ADE <= 2.5 against 10 to the
  // others), one at x = 20 with y = 3 there (alone at candidate 2), one at x = 0.5 (candidate 0).
  auto line = [](double x, double near_y) {
    Pairs t{};
    for (int i = 0; i < 12; ++i) t[2 * i] = x, t[2 * i + 1] = i < kRefinedWaypoints ? near_y : 0;
    return t;
  };
  std::vector<Pairs> cands = {line(0, 0), line(10, 0), line(20, 0)};
  const std::vector<Pairs> samples = {line(10, 0), line(10, 1), line(10, 5), line(20, 3), line(0.5, 0)};
  RefineNearTerm(samples, &cands);
  EXPECT_EQ(cands[0], line(0, 0));   // the median is never moved
  EXPECT_EQ(cands[2], line(20, 0));  // one sample is no estimate of anything
  for (int i = 0; i < 12; ++i) {     // the middle of 0, 1, 5 for the first 3 s, the rest kept
    EXPECT_NEAR(cands[1][2 * i], 10.0, 1e-6) << i;
    EXPECT_NEAR(cands[1][2 * i + 1], i < kRefinedWaypoints ? 1.0 : 0.0, 1e-6) << i;
  }
}

// ---- dataset ----

TEST(Dataset, PromptSwitchesAndTargetText) {
  const fs::path dir = TempDir("dataset");
  WriteShards(dir, FourRows());
  PromptOptions on;
  auto ex = AssembleExamples(PathsIn(dir), on, true);
  ASSERT_TRUE(ex.ok()) << ex.status().ToString();
  ASSERT_EQ(ex->size(), 4u);
  const Example& b = (*ex)[1];
  EXPECT_EQ(b.token, "tok-b");
  EXPECT_EQ(b.reasoning, "Perception: a bend to the left. Action: steer left.");
  EXPECT_NE(b.user.find("Command: Slight_Left."), std::string::npos);
  EXPECT_NE(b.user.find("speed 5.00 m/s"), std::string::npos);
  EXPECT_NE(b.user.find("(-10.00, 0.00, 0.00), (-7.50, 0.00, 0.00)"), std::string::npos);
  EXPECT_EQ(b.target.substr(0, 28), "(2.50, 0.26), (5.00, 0.51), ");
  PromptOptions off;
  off.reason = false;
  off.command = false;
  ShardPaths only_clips;
  only_clips.clips = PathsIn(dir).clips;
  auto ex2 = AssembleExamples(only_clips, off, true);
  ASSERT_TRUE(ex2.ok()) << ex2.status().ToString();
  EXPECT_TRUE((*ex2)[1].reasoning.empty());
  EXPECT_EQ((*ex2)[1].user.find("Command"), std::string::npos);
  // chat export
  const std::string jsonl = (dir / "chat.jsonl").string();
  ASSERT_TRUE(WriteChatJsonl(*ex, jsonl).ok());
  std::ifstream in(jsonl);
  std::string line;
  int lines = 0;
  while (std::getline(in, line)) {
    auto j = nlohmann::json::parse(line);
    EXPECT_EQ(j["messages"].size(), 3u);
    EXPECT_EQ(j["messages"][2]["role"], "assistant");
    if (lines == 1) {
      EXPECT_EQ(j["messages"][2]["content"], b.target);
    }
    ++lines;
  }
  EXPECT_EQ(lines, 4);
}

TEST(Dataset, BadInputIsAnError) {
  const fs::path dir = TempDir("bad");
  auto rows = FourRows();
  WriteShards(dir, rows, false, {"tok-a", "tok-b", "tok-x", "tok-d"});
  PromptOptions p;
  auto r = AssembleExamples(PathsIn(dir), p, true);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("row 2"), std::string::npos) << r.status().ToString();
  EXPECT_NE(r.status().message().find("tok-x"), std::string::npos);
  const fs::path good = TempDir("good");
  WriteShards(good, rows);
  ShardPaths missing = PathsIn(good);
  missing.reasons = (good / "nope.arrow").string();
  EXPECT_EQ(AssembleExamples(missing, p, true).status().code(), StatusCode::kNotFound);
  const fs::path empty = TempDir("empty");
  WriteShards(empty, {});
  EXPECT_FALSE(AssembleExamples(PathsIn(empty), p, true).ok());
  ShardPaths no_cmd = PathsIn(dir);
  no_cmd.commands.clear();
  EXPECT_EQ(AssembleExamples(no_cmd, p, true).status().code(), StatusCode::kInvalidArgument);
}

TEST(Dataset, SplitByScenePartitionsRowAlignedShards) {
  const fs::path dir = TempDir("split");
  WriteShards(dir, FourRows());  // rows alternate scene-0, scene-1
  SplitOptions o;
  o.shards = {(dir / "clips.arrow").string(), (dir / "commands.arrow").string()};
  o.out_dir = (dir / "out").string();
  o.num_val_scenes = 1;
  ASSERT_TRUE(SplitByScene(o).ok());
  ShardPaths tr, va;
  tr.clips = (dir / "out" / "train_clips.arrow").string();
  tr.commands = (dir / "out" / "train_commands.arrow").string();
  va.clips = (dir / "out" / "val_clips.arrow").string();
  va.commands = (dir / "out" / "val_commands.arrow").string();
  PromptOptions p;
  p.reason = false;
  auto t = AssembleExamples(tr, p, true);
  auto v = AssembleExamples(va, p, true);
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  ASSERT_EQ(t->size(), 2u);
  ASSERT_EQ(v->size(), 2u);
  EXPECT_EQ((*t)[0].scene_name, (*t)[1].scene_name);
  EXPECT_NE((*t)[0].scene_name, (*v)[0].scene_name);
  o.num_val_scenes = 2;  // all scenes: nothing left to train on
  EXPECT_FALSE(SplitByScene(o).ok());
}

// ---- training ----

TEST(Train, SameLossCurveTwiceAndResumeMatches) {
  const fs::path data = TempDir("det_data");
  WriteShards(data, FourRows());
  auto a = Train(TinyTrain(data, TempDir("det_a")));
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  auto b = Train(TinyTrain(data, TempDir("det_b")));
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  ASSERT_EQ(a->step_losses.size(), 2u);  // 4 examples / (2 x 2) = 1 step per epoch, 2 epochs
  EXPECT_EQ(a->step_losses, b->step_losses);
  EXPECT_GT(a->step_losses[0], 3.0);  // ~ln(vocab) at random init
  TrainOptions other = TinyTrain(data, TempDir("det_c"));
  other.seed = 7;
  EXPECT_NE(Train(other)->step_losses, a->step_losses);
  // 1 epoch, then --resume to 2: the same curve as 2 epochs straight.
  const fs::path rdir = TempDir("det_resume");
  TrainOptions first = TinyTrain(data, rdir);
  first.epochs = 1;
  ASSERT_TRUE(Train(first).ok());
  EXPECT_TRUE(fs::exists(rdir / "checkpoints" / "epoch-1.pt"));
  TrainOptions second = TinyTrain(data, rdir);
  second.resume = true;
  auto r = Train(second);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->start_epoch, 1);
  ASSERT_EQ(r->step_losses.size(), 1u);
  EXPECT_NEAR(r->step_losses[0], a->step_losses[1], 1e-5);
  std::ifstream csv(rdir / "metrics.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header, "epoch,step,kind,lr,loss,target_tokens,tokens_per_s");
  // The TensorBoard file: one (the resumed run's replaces the first run's), holding both epochs'
  // losses, the one kept from before the resume included.
  std::vector<fs::path> events;
  for (const auto& e : fs::directory_iterator(rdir)) {
    if (e.path().filename().string().find("tfevents") != std::string::npos) events.push_back(e.path());
  }
  ASSERT_EQ(events.size(), 1u);
  std::string version;
  const auto scalars = ReadEventFile(events[0], &version);
  EXPECT_EQ(version, "brain.Event:2");
  std::vector<std::pair<int64_t, float>> losses;
  for (const auto& r : scalars) {
    if (r.tag == "train/loss") losses.emplace_back(r.step, r.value);
  }
  ASSERT_EQ(losses.size(), 2u);
  EXPECT_EQ(losses[0].first, 0);
  EXPECT_EQ(losses[1].first, 1);
  EXPECT_NEAR(losses[0].second, a->step_losses[0], 1e-5);
  EXPECT_NEAR(losses[1].second, r->step_losses[0], 1e-5);
}

TEST(Train, OverfitsFourExamplesAndPredictsTheirWaypoints) {
  const fs::path data = TempDir("overfit_data");
  const auto rows = FourRows();
  WriteShards(data, rows);
  const fs::path model = TempDir("overfit_model");
  TrainOptions o = TinyTrain(data, model);
  o.prompt.reason = false;  // shorter sequences: faster
  o.epochs = 160;
  o.grad_accum = 1;
  o.batch_size = 4;
  o.lr = 3e-3;
  o.warmup_frac = 0.05;
  o.threads = 1;  // 2 threads under a parallel ctest oversubscribe the cores (OpenMP spin-waits)
  auto s = Train(o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_LT(s->step_losses.back(), 0.05);
  PredictOptions p;
  p.model_dir = model.string();
  p.shards = PathsIn(data);
  p.out_path = (model / "pred.arrow").string();
  p.k = 3;
  auto ps = Predict(p);
  ASSERT_TRUE(ps.ok()) << ps.status().ToString();
  EXPECT_EQ(ps->parse_failures, 0);
  EXPECT_EQ(ps->candidates, 12);
  auto reader = ShardReader::Open(p.out_path).value();
  auto batch = reader->ReadBatch(0).value();
  auto list = AsList(batch.column(reader->ColumnIndex("waypoints").value())).value();
  auto xy = AsFlatFixedSizeList<double>(*list.child, 24).value();
  for (int i = 0; i < 4; ++i) {
    const std::vector<double> want = FutureOf(rows[i], i);
    const int64_t c = list.begin(i);  // greedy candidate
    for (int w = 0; w < 12; ++w) {
      EXPECT_NEAR(xy[24 * c + 2 * w], want[3 * w], 0.011) << "row " << i << " waypoint " << w;
      EXPECT_NEAR(xy[24 * c + 2 * w + 1], want[3 * w + 1], 0.011) << "row " << i << " waypoint " << w;
    }
  }
  // Consensus of 8 samples: 3 candidates per row, the first (their median) on the memorized
  // waypoints too, its log-prob scored by a full forward pass. Where its text is the greedy one,
  // that score must equal the log-prob the KV-cached decoder summed for the greedy candidate.
  auto lps = [](const std::string& path) {
    auto r = ShardReader::Open(path).value();
    auto b = r->ReadBatch(0).value();
    auto l = AsList(b.column(r->ColumnIndex("candidate_logprob").value())).value();
    auto t = AsList(b.column(r->ColumnIndex("candidate_text").value())).value();
    auto lv = AsNumeric<double>(*l.child).value();
    auto tv = AsString(*t.child).value();
    std::vector<std::pair<std::string, double>> first;
    for (int i = 0; i < 4; ++i) first.emplace_back(std::string(tv[t.begin(i)]), lv[l.begin(i)]);
    return first;
  };
  const auto greedy = lps(p.out_path);
  p.samples = 8;
  p.out_path = (model / "pred_consensus.arrow").string();
  ps = Predict(p);
  ASSERT_TRUE(ps.ok()) << ps.status().ToString();
  EXPECT_EQ(ps->candidates, 12);
  EXPECT_EQ(ps->parse_failures, 0);
  const std::vector<double> cons = WaypointValues(p.out_path);
  ASSERT_EQ(cons.size(), 4u * 3u * 24u);
  const auto first = lps(p.out_path);
  int same_text = 0;
  for (int i = 0; i < 4; ++i) {
    const std::vector<double> want = FutureOf(rows[i], i);
    for (int w = 0; w < 12; ++w) EXPECT_NEAR(cons[72 * i + 2 * w], want[3 * w], 0.021) << "row " << i;
    EXPECT_LE(first[i].second, 0.0);
    EXPECT_GT(first[i].second, -20.0);  // a memorized text; an unrelated one scores hundreds of nats lower
    if (first[i].first == greedy[i].first) {
      ++same_text;
      EXPECT_NEAR(first[i].second, greedy[i].second, 1e-3) << "row " << i;
    }
  }
  EXPECT_GT(same_text, 0);
  // The default selection is risk; --select clusters draws the same samples (per-row seeds), so
  // candidate 0, their median, is the same.
  EXPECT_EQ(p.select, Selection::kRisk);
  p.select = Selection::kClusters;
  p.out_path = (model / "pred_clusters.arrow").string();
  ASSERT_TRUE(Predict(p).ok());
  const std::vector<double> clusters = WaypointValues(p.out_path);
  ASSERT_EQ(clusters.size(), cons.size());
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 24; ++j) EXPECT_EQ(clusters[72 * i + j], cons[72 * i + j]) << "row " << i;
  }
  p.select = Selection::kRisk;
  p.samples = 2;  // fewer than k
  EXPECT_FALSE(Predict(p).ok());

  // --init: fine-tuning starts from the overfit weights (first-step loss near the final one, not
  // ~ln(vocab)), with its tokenizer and architecture whatever the preset flags say.
  const fs::path tuned = TempDir("init_model");
  TrainOptions f = TinyTrain(data, tuned);
  f.prompt.reason = false;
  f.init_dir = model.string();
  f.model.n_layers = 5;  // ignored: the init model's architecture wins
  f.epochs = 1;
  f.grad_accum = 1;
  f.batch_size = 4;
  f.lr = 1e-5;
  auto fs_ = Train(f);
  ASSERT_TRUE(fs_.ok()) << fs_.status().ToString();
  EXPECT_LT(fs_->step_losses[0], 0.1);
  EXPECT_EQ(ReadFileToString((tuned / "tokenizer.json").string()).value(),
            ReadFileToString((model / "tokenizer.json").string()).value());
  std::ifstream ca(model / "config.json"), cb(tuned / "config.json");
  EXPECT_EQ(nlohmann::json::parse(ca)["model"], nlohmann::json::parse(cb)["model"]);
  f.prompt.image = f.model.image = true;  // the init model has no image encoder
  WriteShards(data, rows, /*images=*/true);
  f.out_dir = TempDir("init_image").string();
  auto bad = Train(f);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().ToString().find("image encoder"), std::string::npos) << bad.status().ToString();
  f.prompt.image = f.model.image = false;
  f.init_dir = (model / "missing").string();
  bad = Train(f);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().ToString().find("--init"), std::string::npos) << bad.status().ToString();
}

// Greedy waypoints (k = 1) of a model on the shards in `data`, written beside them as `name`.
std::vector<double> GreedyWaypoints(const fs::path& model, const fs::path& data, const std::string& name) {
  PredictOptions p;
  p.model_dir = model.string();
  p.shards = PathsIn(data);
  p.out_path = (data / name).string();
  p.k = 1;
  auto s = Predict(p);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return s.ok() ? WaypointValues(p.out_path) : std::vector<double>{};
}

// The ego encoder reads the command one-hot only when the command is part of the prompt: with
// --no-command, clips whose commands differ must get byte-identical predictions.
TEST(Train, NoCommandHidesTheCommandFromTheEgoEncoderToo) {
  const auto rows = FourRows();
  const fs::path data = TempDir("nocmd_data");
  WriteShards(data, rows);
  std::vector<Row> flipped = rows;
  for (Row& r : flipped) r.command = "Hard_Left";
  const fs::path data2 = TempDir("nocmd_data2");
  WriteShards(data2, flipped);
  const fs::path model = TempDir("nocmd_model");
  TrainOptions o = TinyTrain(data, model);
  ASSERT_EQ(o.model.ego_tokens, 4);  // the preset's ego encoder is on
  o.prompt.reason = false;
  o.prompt.command = false;
  o.epochs = 3;
  ASSERT_TRUE(Train(o).ok());
  std::ifstream cfg(model / "config.json");
  const auto j = nlohmann::json::parse(cfg);
  EXPECT_EQ(j["model"]["ego_tokens"], 4);
  EXPECT_EQ(j["prompt"]["command"], false);
  const std::vector<double> a = GreedyWaypoints(model, data, "pred.arrow");
  ASSERT_EQ(a.size(), 4u * 24u);
  EXPECT_EQ(a, GreedyWaypoints(model, data2, "pred.arrow"));
  // With the command on, the same flip reaches the model (text and ego one-hot): the
  // predictions of a 3-epoch model change somewhere.
  const fs::path model2 = TempDir("cmd_model");
  TrainOptions o2 = TinyTrain(data, model2);
  o2.prompt.reason = false;
  o2.epochs = 3;
  ASSERT_TRUE(Train(o2).ok());
  EXPECT_NE(GreedyWaypoints(model2, data, "pred2.arrow"), GreedyWaypoints(model2, data2, "pred2.arrow"));
}

TEST(Predict, RandomWeightsStillParseIntoTwelveWaypoints) {
  const fs::path data = TempDir("random_data");
  WriteShards(data, FourRows(), /*images=*/true);
  const fs::path model = TempDir("random_model");
  TrainOptions o = TinyTrain(data, model);
  o.model.image = true;  // the CNN path too
  o.prompt.image = true;
  o.max_steps = 1;
  o.epochs = 1;
  ASSERT_TRUE(Train(o).ok());
  PredictOptions p;
  p.model_dir = model.string();
  p.shards = PathsIn(data);
  p.out_path = (model / "pred.arrow").string();
  p.k = 4;
  p.batch_size = 3;  // a partial last batch
  auto ps = Predict(p);
  ASSERT_TRUE(ps.ok()) << ps.status().ToString();
  EXPECT_EQ(ps->rows, 4);
  EXPECT_EQ(ps->candidates, 16);
  EXPECT_EQ(ps->parse_failures, 0);
  // Same seed, same candidates (per-row RNG: batching does not matter).
  p.batch_size = 4;
  p.out_path = (model / "pred2.arrow").string();
  ASSERT_TRUE(Predict(p).ok());
  EXPECT_EQ(WaypointValues((model / "pred.arrow").string()), WaypointValues(p.out_path));
  // Without the grammar a random model rarely emits 12 well-formed pairs.
  p.constrained = false;
  p.out_path = (model / "pred3.arrow").string();
  auto un = Predict(p);
  ASSERT_TRUE(un.ok());
  EXPECT_GT(un->parse_failures, 0);
}

TEST(Checkpoint, CorruptOrMismatchedIsAnError) {
  const fs::path data = TempDir("ckpt_data");
  WriteShards(data, FourRows());
  const fs::path model = TempDir("ckpt_model");
  TrainOptions o = TinyTrain(data, model);
  o.epochs = 1;
  ASSERT_TRUE(Train(o).ok());
  PredictOptions p;
  p.model_dir = model.string();
  p.shards = PathsIn(data);
  p.out_path = (model / "pred.arrow").string();
  p.k = 1;
  // config edited after training: fingerprint mismatch
  const fs::path cfg = model / "config.json";
  const std::string text = ReadFileToString(cfg.string()).value();
  auto j = nlohmann::json::parse(text);
  j["model"]["n_layers"] = 3;
  ASSERT_TRUE(WriteFileAtomic(cfg.string(), j.dump(2) + "\n").ok());
  auto r = Predict(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("another model"), std::string::npos) << r.status().ToString();
  ASSERT_TRUE(WriteFileAtomic(cfg.string(), text).ok());
  // truncated weights
  const fs::path pt = model / "model.pt";
  const auto size = fs::file_size(pt);
  fs::resize_file(pt, size / 2);
  r = Predict(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("corrupt"), std::string::npos) << r.status().ToString();
}

TEST(Train, NanLossStopsWithStepNamed) {
  const fs::path data = TempDir("nan_data");
  WriteShards(data, FourRows());
  TrainOptions o = TinyTrain(data, TempDir("nan_model"));
  o.lr = 1e30;
  o.warmup_frac = 0;
  o.epochs = 4;
  o.grad_accum = 1;
  auto r = Train(o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("non-finite"), std::string::npos) << r.status().ToString();
  EXPECT_NE(r.status().message().find("step"), std::string::npos);
}

TEST(Train, LongReasoningIsTruncatedAndCounted) {
  auto rows = FourRows();
  std::string long_reason;
  for (int i = 0; i < 200; ++i) long_reason += "very long reasoning ";
  rows[0].reason = long_reason;
  const fs::path data = TempDir("long_data");
  WriteShards(data, rows);
  TrainOptions o = TinyTrain(data, TempDir("long_model"));
  o.max_steps = 1;
  auto r = Train(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->truncated_prompts, 1);
  o.model.context = 64;  // not even the prompt without reasoning fits
  o.out_dir = TempDir("long_model2").string();
  auto bad = Train(o);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("context"), std::string::npos) << bad.status().ToString();
}

TEST(Mlp, BaselineTrainsAndPredictsOneCandidate) {
  const fs::path data = TempDir("mlp_data");
  WriteShards(data, FourRows());
  const fs::path model = TempDir("mlp_model");
  TrainOptions o = TinyTrain(data, model);
  o.model.kind = "mlp";
  o.prompt.reason = false;
  o.epochs = 300;
  o.batch_size = 4;
  o.lr = 3e-3;
  auto s = Train(o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_LT(s->step_losses.back(), s->step_losses.front() * 0.2);
  PredictOptions p;
  p.model_dir = model.string();
  p.shards = PathsIn(data);
  p.out_path = (model / "pred.arrow").string();
  auto ps = Predict(p);
  ASSERT_TRUE(ps.ok()) << ps.status().ToString();
  EXPECT_EQ(ps->candidates, 4);
  // A command the training set never had (Hard_Right) must not blow the input up: the one-hot
  // is not divided by a near-zero training spread. The hand bound: the prediction moves by less
  // than the largest future distance of the fixture (8 m/s x 6 s = 48 m) from the seen-command one.
  std::vector<Row> unseen = FourRows();
  for (Row& r : unseen) r.command = "Hard_Right";
  const fs::path data2 = TempDir("mlp_unseen");
  WriteShards(data2, unseen);
  p.shards = PathsIn(data2);
  p.out_path = (data2 / "pred.arrow").string();
  ASSERT_TRUE(Predict(p).ok());
  const std::vector<double> seen = WaypointValues((model / "pred.arrow").string());
  const std::vector<double> other = WaypointValues(p.out_path);
  ASSERT_EQ(seen.size(), other.size());
  for (size_t i = 0; i < seen.size(); ++i) EXPECT_LT(std::abs(seen[i] - other[i]), 48.0) << "value " << i;
  // Normalized inputs are clamped at 10 sigma: training had yaw rate 0 everywhere (std floor
  // 0.01), so 0.05 rad/s (5 sigma) moves the prediction, while 0.5 and 5 rad/s (50 and 500 sigma)
  // both read as 10 sigma and predict the same.
  auto with_yaw = [&](double yaw, const std::string& name) {
    std::vector<Row> r = FourRows();
    for (Row& x : r) x.yaw_rate = yaw;
    const fs::path d = TempDir(name);
    WriteShards(d, r);
    p.shards = PathsIn(d);
    p.out_path = (d / "pred.arrow").string();
    EXPECT_TRUE(Predict(p).ok());
    return WaypointValues(p.out_path);
  };
  EXPECT_NE(with_yaw(0.05, "mlp_yaw5"), seen);
  EXPECT_EQ(with_yaw(0.5, "mlp_yaw50"), with_yaw(5.0, "mlp_yaw500"));
}

TEST(SharedData, ReleasedMiniRecordsAssembleAndExport) {
  const std::string jsonl = "../shared/data/navidrive-reasons/nuscenes_reasons_mini_Qwen_8B.jsonl";
  const char* bin = std::getenv("NAVIDRIVE_BIN");
  if (!fs::exists(jsonl) || bin == nullptr) GTEST_SKIP() << "../shared/data/navidrive-reasons or NAVIDRIVE_BIN absent";
  const fs::path dir = TempDir("mini");
  const std::string cmd = std::string(bin) + "/nusc-slice import-navidrive " + jsonl + " --out " + dir.string() + " -q";
  if (!fs::exists(std::string(bin) + "/nusc-slice")) GTEST_SKIP() << "nusc-slice not built";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  ShardPaths p = PathsIn(dir);
  p.actions = (dir / "actions.arrow").string();
  PromptOptions opt;
  opt.target = Target::kActions;
  auto ex = AssembleExamples(p, opt, true);
  ASSERT_TRUE(ex.ok()) << ex.status().ToString();
  EXPECT_EQ(ex->size(), 195u);
  int with_reason = 0;
  for (const auto& e : *ex) {
    with_reason += e.reasoning.find("Perception") != std::string::npos;
    EXPECT_TRUE(ParsePairs(e.target, 2, 3).has_value()) << e.target;
  }
  EXPECT_EQ(with_reason, 195);
}

}  // namespace
}  // namespace navidrive::driver
