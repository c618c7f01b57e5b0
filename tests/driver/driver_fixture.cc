#include "driver_fixture.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>

#include "shard/declared.h"
#include "shard/reader.h"
#include "shard/writer.h"

namespace navidrive::driver::testing {

using namespace navidrive::shard;
namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const auto dir = fs::temp_directory_path() / ("navidrive_driver_test_" + std::to_string(::getpid())) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::vector<double> FutureOf(const Row& r, int index) {
  std::vector<double> wp;
  const double lateral = r.command == "Slight_Left" ? 0.25 : r.command == "Slight_Right" ? -0.25 : 0.0;
  for (int i = 0; i < 12; ++i) wp.insert(wp.end(), {r.speed * 0.5 * (i + 1), lateral * (i + 1) + 0.01 * index, 0.0});
  return wp;
}

void WriteShards(const fs::path& dir, const std::vector<Row>& rows, bool images,
                 const std::vector<std::string>& command_tokens) {
  const DeclaredSchema* clips = FindDeclaredSchema("clips").value();
  Schema schema = clips->ToSchema();
  if (images) schema.fields.push_back({"image_paths", DataType::FixedSizeList(DataType::Utf8(), 6, true), false, {}});
  clips->BaseMetadata("driver_test").StampOnto(&schema);
  auto w = ShardWriter::Open((dir / "clips.arrow").string(), schema).value();
  for (size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    ASSERT_TRUE(w->column<StringBuilder>("token").Append(r.token).ok());
    const std::string scene = r.scene.value_or("scene-" + std::to_string(i % 2));
    ASSERT_TRUE(w->column<StringBuilder>("scene_name").Append(scene).ok());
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
  o.model = PresetConfig(Preset::kTiny);
  o.out_dir = out.string();
  o.epochs = 2;
  o.grad_accum = 2;
  o.batch_size = 2;
  o.threads = 1;
  return o;
}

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

}  // namespace navidrive::driver::testing
