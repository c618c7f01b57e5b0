// The predictions shard's params metadata (sample/predictions_writer.h): written through
// nlohmann, spelled as the fmt text earlier versions wrote, byte for byte.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include "driver/sample/predictions_writer.h"

namespace navidrive::driver {
namespace {

std::string FmtParams(const PredictOptions& o, const char* preset) {
  return fmt::format(
      R"({{"subcommand":"predict","k":{},"greedy_first":{},"samples":{},"temperature":{},"top_p":{},"constrained":{},"stride":{},"seed":{},"model":"{}"}})",
      o.k, o.samples == 0 && o.greedy_first, o.samples, o.temperature, o.top_p, o.constrained, o.stride, o.seed, preset);
}

TEST(PredictionsWriter, ParamsJsonHasTheEarlierBytes) {
  PredictOptions o;
  const ModelConfig tiny = PresetConfig(Preset::kTiny);
  EXPECT_EQ(PredictParamsJson(o, tiny),
            R"({"subcommand":"predict","k":6,"greedy_first":true,"samples":0,"temperature":0.7,"top_p":0.8,)"
            R"("constrained":true,"stride":1,"seed":0,"model":"tiny"})");
  o.samples = 96, o.k = 6, o.stride = 240, o.seed = 18446744073709551615ULL, o.constrained = false;
  for (int t = 1; t <= 300; ++t) {
    o.temperature = t / 100.0;
    o.top_p = std::min(1.0, t / 250.0);
    ASSERT_EQ(PredictParamsJson(o, PresetConfig(Preset::kSmall)), FmtParams(o, "small")) << t;
  }
  for (double v : {1.0, 2.0, 1e-5, 0.123456789, 0.333, 1.0 / 3, 12.5, 100.0}) {
    o.temperature = v;
    EXPECT_EQ(PredictParamsJson(o, tiny), FmtParams(o, "tiny")) << v;
  }
}

}  // namespace
}  // namespace navidrive::driver
