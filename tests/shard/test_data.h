// A deterministic table that exercises every column type the shards support, held as plain C++
// values so tests compare what the reader returns against the source, not against the writer.
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "shard/types.h"
#include "shard/writer.h"

namespace navidrive::shard::testing {

struct Row {
  int8_t i8;
  int16_t i16;
  int32_t i32;
  int64_t i64;
  uint8_t u8;
  uint16_t u16;
  uint32_t u32;
  uint64_t u64;
  float f32;
  std::optional<double> f64;  // null every 5th row
  bool flag;
  std::optional<std::string> text;  // null every 7th row
  std::string bytes;                // binary
  double xyz[3];                    // fixed_size_list<float64, 3>
  std::optional<std::vector<float>> samples;               // list<float32>, null every 11th row
  std::vector<std::vector<double>> pairs;                 // list<fixed_size_list<float64, 2>>
  std::optional<std::pair<float, std::string>> agent;      // struct<x: float32, name: utf8>, null every 6th
};

inline std::vector<Row> MakeRows(int64_t n, uint64_t seed = 1) {
  std::vector<Row> rows;
  uint64_t s = seed * 0x9E3779B97F4A7C15ull + 12345;
  auto next = [&]() {
    s ^= s << 13;
    s ^= s >> 7;
    s ^= s << 17;
    return s;
  };
  for (int64_t i = 0; i < n; ++i) {
    Row r;
    r.i8 = static_cast<int8_t>(static_cast<int64_t>(next() % 256) - 128);
    r.i16 = static_cast<int16_t>(static_cast<int64_t>(next() % 65536) - 32768);
    r.i32 = static_cast<int32_t>(next());
    r.i64 = static_cast<int64_t>(next());
    r.u8 = static_cast<uint8_t>(next());
    r.u16 = static_cast<uint16_t>(next());
    r.u32 = static_cast<uint32_t>(next());
    r.u64 = next() >> 12;  // keep within 2^53 so JSON numbers stay exact
    r.i64 >>= 12;
    r.f32 = static_cast<float>(static_cast<int64_t>(next() % 2000001) - 1000000) / 1024.0f;
    if (i % 5 != 3) r.f64 = static_cast<double>(static_cast<int64_t>(next() % 2000001) - 1000000) / 4096.0;
    r.flag = next() % 3 == 0;
    if (i % 7 != 2) {
      static const char* kWords[] = {"Keep_Straight", "Hard_Left", "pedestrian ahead, slow down", "", "ünïcödé → ok",
                                     "comma, \"quote\"\nnewline"};
      r.text = std::string(kWords[next() % 6]) + std::to_string(i);
    }
    for (int k = 0; k < static_cast<int>(next() % 5); ++k) r.bytes.push_back(static_cast<char>(next() % 256));
    for (double& v : r.xyz) v = static_cast<double>(static_cast<int64_t>(next() % 20001) - 10000) / 100.0;
    if (i % 11 != 4) {
      std::vector<float> v(next() % 6);
      for (float& x : v) x = static_cast<float>(next() % 1000) / 8.0f;
      r.samples = v;
    }
    const int np = static_cast<int>(next() % 4);
    for (int k = 0; k < np; ++k) {
      r.pairs.push_back({static_cast<double>(next() % 100) / 4.0, -static_cast<double>(next() % 100) / 16.0});
    }
    if (i % 6 != 1) r.agent = std::make_pair(static_cast<float>(next() % 64) / 2.0f, "agent-" + std::to_string(i));
    rows.push_back(std::move(r));
  }
  return rows;
}

inline Schema MakeSchema() {
  Schema s;
  s.fields = {
      {"i8", DataType::Int8(), false, {}},
      {"i16", DataType::Int16(), false, {}},
      {"i32", DataType::Int32(), false, {}},
      {"i64", DataType::Int64(), false, {}},
      {"u8", DataType::UInt8(), false, {}},
      {"u16", DataType::UInt16(), false, {}},
      {"u32", DataType::UInt32(), false, {}},
      {"u64", DataType::UInt64(), false, {}},
      {"f32", DataType::Float32(), false, {{"unit", "m"}}},
      {"f64", DataType::Float64(), true, {}},
      {"flag", DataType::Bool(), false, {}},
      {"text", DataType::Utf8(), true, {}},
      {"bytes", DataType::Binary(), false, {}},
      {"xyz", DataType::FixedSizeList(DataType::Float64(), 3, false), false, {}},
      {"samples", DataType::List(DataType::Float32(), false), true, {}},
      {"pairs", DataType::List(DataType::FixedSizeList(DataType::Float64(), 2, false), false), false, {}},
      {"agent", DataType::Struct({{"x", DataType::Float32(), true, {}}, {"name", DataType::Utf8(), true, {}}}), true, {}},
  };
  s.metadata = {{"navidrive.schema", "test"}, {"note", "every type"}};
  return s;
}

inline Status WriteRows(ShardWriter* w, const std::vector<Row>& rows) {
  auto& b = w->builder();
  for (const Row& r : rows) {
    b.column<NumericBuilder<int8_t>>("i8").Append(r.i8);
    b.column<NumericBuilder<int16_t>>("i16").Append(r.i16);
    b.column<NumericBuilder<int32_t>>("i32").Append(r.i32);
    b.column<NumericBuilder<int64_t>>("i64").Append(r.i64);
    b.column<NumericBuilder<uint8_t>>("u8").Append(r.u8);
    b.column<NumericBuilder<uint16_t>>("u16").Append(r.u16);
    b.column<NumericBuilder<uint32_t>>("u32").Append(r.u32);
    b.column<NumericBuilder<uint64_t>>("u64").Append(r.u64);
    b.column<NumericBuilder<float>>("f32").Append(r.f32);
    auto& f64 = b.column<NumericBuilder<double>>("f64");
    r.f64 ? f64.Append(*r.f64) : f64.AppendNull();
    b.column<BoolBuilder>("flag").Append(r.flag);
    auto& text = b.column<StringBuilder>("text");
    if (r.text) {
      NAVI_RETURN_IF_ERROR(text.Append(*r.text));
    } else {
      text.AppendNull();
    }
    NAVI_RETURN_IF_ERROR(b.column<StringBuilder>("bytes").Append(r.bytes));
    b.column<FixedSizeListBuilder>("xyz").AppendValues(r.xyz);
    auto& samples = b.column<ListBuilder>("samples");
    if (r.samples) {
      samples.Append();
      samples.child_as<NumericBuilder<float>>().AppendValues(r.samples->data(), static_cast<int64_t>(r.samples->size()));
    } else {
      samples.AppendNull();
    }
    auto& pairs = b.column<ListBuilder>("pairs");
    pairs.Append();
    for (const auto& p : r.pairs) pairs.child_as<FixedSizeListBuilder>().AppendValues(p.data());
    auto& agent = b.column<StructBuilder>("agent");
    if (r.agent) {
      agent.Append();
      agent.child_as<NumericBuilder<float>>(0).Append(r.agent->first);
      NAVI_RETURN_IF_ERROR(agent.child_as<StringBuilder>(1).Append(r.agent->second));
    } else {
      agent.AppendNull();
    }
    NAVI_RETURN_IF_ERROR(w->EndRows());
  }
  return Status::Ok();
}

}  // namespace navidrive::shard::testing
