#include "clip/clips_shard.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "clip/row_shards.h"
#include "common/clips_shard.h"
#include "shard/declared.h"
#include "shard/writer.h"

namespace navidrive::clip {
namespace {

std::string TempPath(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / "navidrive_clips_shard_test";
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

test_common::ClipsShardRow Row(const std::string& token, double offset) {
  test_common::ClipsShardRow r;
  r.token = token;
  r.scene_name = "scene-" + token;
  r.timestamp_us = 1000 + static_cast<int64_t>(offset);
  for (int i = 0; i < kPastWidth; ++i) r.wp_past[i] = -offset - i;
  for (int i = 0; i < kFutureWidth; ++i) r.wp_future[i] = offset + 0.5 * i;
  r.speed_mps = 3 + offset;
  r.accel_mps2 = {0.25, -0.5};
  r.yaw_rate_rps = 0.125;
  return r;
}

TEST(ClipsReader, RequiredColumnsAreViewsAndAbsentOptionalsAreEmpty) {
  const std::string path = TempPath("required.arrow");
  test_common::ClipsShardColumns columns;
  columns.agents = false;
  ASSERT_TRUE(test_common::WriteClipsShard(path, {Row("a", 0), Row("b", 10)}, columns).ok());
  auto reader = ClipsReader::Open(path);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  EXPECT_EQ((*reader)->num_rows(), 2);
  for (int c = 0; c < kNumOptionalColumns; ++c) EXPECT_FALSE((*reader)->has(static_cast<ClipsColumn>(c)));
  auto batch = (*reader)->ReadBatch(0);
  ASSERT_TRUE(batch.ok()) << batch.status().ToString();
  EXPECT_EQ(batch->first_row, 0);
  EXPECT_EQ(batch->token[1], "b");
  EXPECT_EQ(batch->scene_name[1], "scene-b");
  EXPECT_EQ(batch->timestamp_us[1], 1010);
  EXPECT_EQ(batch->wp_future.width, kFutureWidth);
  EXPECT_EQ(batch->wp_future.at(1, kEndpointX), 10 + 0.5 * kEndpointX);
  EXPECT_EQ(batch->wp_past.row(1)[kPastWidth - 1], -10 - (kPastWidth - 1));
  EXPECT_EQ(batch->speed_mps[1], 13);
  EXPECT_EQ(batch->accel_mps2.at(1, 1), -0.5);
  EXPECT_EQ(batch->yaw_rate_rps[0], 0.125);
  EXPECT_EQ(batch->ego_state_source[0], "can_bus");
  EXPECT_FALSE(batch->agents || batch->image_paths || batch->keyframe_time_s || batch->cam_intrinsic);
  auto tokens = (*reader)->ReadTokens();
  ASSERT_TRUE(tokens.ok());
  EXPECT_EQ(*tokens, (std::vector<std::string>{"a", "b"}));
}

TEST(ClipsReader, OptionalColumnsArePresentWithTheirValues) {
  const std::string path = TempPath("optional.arrow");
  test_common::ClipsShardRow row = Row("a", 0);
  row.image_paths = {"b.jpg", "bl.jpg", "", "front.jpg", "fr.jpg", "br.jpg"};  // CAM_FRONT_LEFT absent
  row.cam_intrinsic[kCamFront * kIntrinsicValues] = 1266.0;
  row.cam_extrinsic[kCamFront * kExtrinsicValues + 3] = 0.5;
  test_common::ClipsShardAgent agent;
  agent.frame = 2;
  agent.x = 7.5;
  agent.category = "human.pedestrian.adult";
  row.agents = {agent};
  test_common::ClipsShardColumns columns;
  columns.image_paths = columns.calibration = columns.agents = columns.keyframe_times = true;
  ASSERT_TRUE(test_common::WriteClipsShard(path, {row}, columns).ok());
  auto reader = ClipsReader::Open(path);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  EXPECT_TRUE((*reader)->has(ClipsColumn::kAgents));
  EXPECT_FALSE((*reader)->has(ClipsColumn::kLidarPath));
  auto batch = (*reader)->ReadBatch(0);
  ASSERT_TRUE(batch.ok()) << batch.status().ToString();
  ASSERT_TRUE(batch->image_paths && batch->cam_intrinsic && batch->cam_extrinsic && batch->agents &&
              batch->keyframe_time_s);
  EXPECT_EQ(batch->image_paths->size(0), kNumCameras);
  EXPECT_EQ(batch->image_paths->camera(0, kCamFront), "front.jpg");
  EXPECT_FALSE(batch->image_paths->camera(0, 2).has_value());
  EXPECT_EQ(batch->cam_intrinsic->at(0, kCamFront * kIntrinsicValues), 1266.0);
  EXPECT_EQ(batch->cam_extrinsic->at(0, kCamFront * kExtrinsicValues + 3), 0.5);
  EXPECT_EQ(batch->keyframe_time_s->at(0, kNumPast), 0.5);
  const AgentsView& a = *batch->agents;
  ASSERT_EQ(a.list.size(0), 1);
  EXPECT_EQ(a.frame[a.list.begin(0)], 2);
  EXPECT_EQ(a.x[a.list.begin(0)], 7.5);
  EXPECT_EQ(a.category[a.list.begin(0)], "human.pedestrian.adult");
}

// import-navidrive writes image_paths as list<utf8>: a record's 6 paths, or none.
TEST(ClipsReader, AcceptsTheOlderListOfImagePaths) {
  const std::string path = TempPath("listed.arrow");
  ClipsWriterOptions options;
  options.columns = {ClipsColumn::kImagePaths};
  options.image_paths_layout = ImagePathsLayout::kAsListed;
  auto meta = ClipsWriter::Metadata("test");
  ASSERT_TRUE(meta.ok());
  auto writer = ClipsWriter::Open(path, options, *meta);
  ASSERT_TRUE(writer.ok()) << writer.status().ToString();
  const test_common::ClipsShardRow r = Row("a", 0);
  const std::vector<std::optional<std::string_view>> six = {"0", "1", "2", "front.jpg", "4", "5"};
  for (int i = 0; i < 2; ++i) {
    ClipsRow row;
    row.token = i == 0 ? "with" : "without";
    row.wp_past = r.wp_past.data();
    row.wp_future = r.wp_future.data();
    row.accel_mps2 = r.accel_mps2.data();
    if (i == 0) row.image_paths = six;
    ASSERT_TRUE((*writer)->Append(row).ok());
  }
  ASSERT_TRUE((*writer)->Finish().ok());

  auto reader = ClipsReader::Open(path);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  auto batch = (*reader)->ReadBatch(0);
  ASSERT_TRUE(batch.ok()) << batch.status().ToString();
  ASSERT_TRUE(batch->image_paths.has_value());
  EXPECT_EQ(batch->image_paths->size(0), kNumCameras);
  EXPECT_EQ(batch->image_paths->camera(0, kCamFront), "front.jpg");
  EXPECT_EQ(batch->image_paths->size(1), 0);
  EXPECT_FALSE(batch->image_paths->camera(1, kCamFront).has_value());
  EXPECT_EQ((*reader)->shard().schema().fields.back().type.ToString(), "list<utf8>");
}

TEST(ClipsReader, RefusesAnOptionalColumnOfTheWrongWidthSayingWhy) {
  const std::string path = TempPath("bad_width.arrow");
  test_common::ClipsShardColumns columns;
  columns.keyframe_times = true;
  columns.keyframe_time_width = 12;
  ASSERT_TRUE(test_common::WriteClipsShard(path, {Row("a", 0)}, columns).ok());
  auto reader = ClipsReader::Open(path);
  ASSERT_FALSE(reader.ok());
  EXPECT_EQ(reader.status().code(), StatusCode::kInvalidData);
  EXPECT_EQ(reader.status().message(), path + ": column 'keyframe_time_s' is fixed_size_list<float64, 12>, expected "
                                              "fixed_size_list<float64, 16>");
}

TEST(ClipsReader, RefusesAShardThatIsNotClipsSayingWhy) {
  const std::string path = TempPath("commands.arrow");
  const shard::DeclaredSchema* commands = shard::FindDeclaredSchema("commands").value();
  shard::Schema schema = commands->ToSchema();
  commands->BaseMetadata("test").StampOnto(&schema);
  auto w = shard::ShardWriter::Open(path, schema);
  ASSERT_TRUE(w.ok());
  ASSERT_TRUE((*w)->column<shard::StringBuilder>("token").Append("a").ok());
  ASSERT_TRUE((*w)->column<shard::StringBuilder>("command").Append("Keep_Straight").ok());
  ASSERT_TRUE((*w)->EndRows(1).ok());
  ASSERT_TRUE((*w)->Finish().ok());
  auto reader = ClipsReader::Open(path);
  ASSERT_FALSE(reader.ok());
  const std::string& m = reader.status().message();
  EXPECT_EQ(m.rfind(path + ": does not match the declared 'clips' schema v1:", 0), 0u) << m;
  EXPECT_NE(m.find("it is a 'commands' shard"), std::string::npos) << m;
  EXPECT_NE(m.find("column 'wp_future' (fixed_size_list<float64, 36>) is missing"), std::string::npos) << m;
}

TEST(ClipsReader, NamesTheFileAndColumnOfANullWaypointItem) {
  const std::string path = TempPath("null_item.arrow");
  const shard::DeclaredSchema* clips = shard::FindDeclaredSchema("clips").value();
  shard::Schema schema = clips->ToSchema();
  clips->BaseMetadata("test").StampOnto(&schema);
  auto w = shard::ShardWriter::Open(path, schema);
  ASSERT_TRUE(w.ok());
  const test_common::ClipsShardRow r = Row("a", 0);
  auto& b = (*w)->builder();
  for (const char* name : {"token", "scene_name", "ego_state_source"}) {
    ASSERT_TRUE(b.column<shard::StringBuilder>(name).Append("x").ok());
  }
  b.column<shard::NumericBuilder<int64_t>>("timestamp_us").Append(0);
  b.column<shard::FixedSizeListBuilder>("wp_past").AppendValues(r.wp_past.data());
  auto& future = b.column<shard::FixedSizeListBuilder>("wp_future");
  future.Append();
  auto& items = future.child_as<shard::NumericBuilder<double>>();
  items.AppendNull();
  for (int i = 1; i < kFutureWidth; ++i) items.Append(i);
  b.column<shard::NumericBuilder<double>>("speed_mps").Append(1);
  b.column<shard::FixedSizeListBuilder>("accel_mps2").AppendValues(r.accel_mps2.data());
  b.column<shard::NumericBuilder<double>>("yaw_rate_rps").Append(0);
  ASSERT_TRUE((*w)->EndRows(1).ok());
  ASSERT_TRUE((*w)->Finish().ok());
  auto reader = ClipsReader::Open(path);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  auto batch = (*reader)->ReadBatch(0);
  ASSERT_FALSE(batch.ok());
  EXPECT_EQ(batch.status().message(), path + ": column 'wp_future' has 1 null items");
}

// A two-row clips shard whose row 1 has a null in `null_column` (a token, a speed: what a polars
// edit leaves), as another writer would write it.
std::string ClipsWithANull(const std::string& name, const std::string& null_column) {
  const std::string path = TempPath(name);
  const shard::DeclaredSchema* clips = shard::FindDeclaredSchema("clips").value();
  shard::Schema schema = clips->ToSchema();
  clips->BaseMetadata("test").StampOnto(&schema);
  auto w = shard::ShardWriter::Open(path, schema);
  EXPECT_TRUE(w.ok());
  auto& b = (*w)->builder();
  for (int row = 0; row < 2; ++row) {
    const test_common::ClipsShardRow r = Row("t" + std::to_string(row), row);
    for (const char* column : {"token", "scene_name", "ego_state_source"}) {
      auto& s = b.column<shard::StringBuilder>(column);
      if (row == 1 && null_column == column) {
        s.AppendNull();
      } else {
        EXPECT_TRUE(s.Append(std::string(column) == "token" ? r.token : "x").ok());
      }
    }
    b.column<shard::NumericBuilder<int64_t>>("timestamp_us").Append(r.timestamp_us);
    b.column<shard::FixedSizeListBuilder>("wp_past").AppendValues(r.wp_past.data());
    b.column<shard::FixedSizeListBuilder>("wp_future").AppendValues(r.wp_future.data());
    auto& speed = b.column<shard::NumericBuilder<double>>("speed_mps");
    row == 1 && null_column == "speed_mps" ? speed.AppendNull() : speed.Append(r.speed_mps);
    b.column<shard::FixedSizeListBuilder>("accel_mps2").AppendValues(r.accel_mps2.data());
    b.column<shard::NumericBuilder<double>>("yaw_rate_rps").Append(r.yaw_rate_rps);
    EXPECT_TRUE((*w)->EndRows(1).ok());
  }
  EXPECT_TRUE((*w)->Finish().ok());
  return path;
}

TEST(ClipsReader, RefusesANullInAColumnDeclaredNotNullNamingRowAndColumn) {
  const std::string speed = ClipsWithANull("null_speed.arrow", "speed_mps");
  auto reader = ClipsReader::Open(speed);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  auto batch = (*reader)->ReadBatch(0);
  ASSERT_FALSE(batch.ok()) << "a null speed was read as whatever the masked buffer holds";
  EXPECT_NE(batch.status().message().find(speed + ": row 1 (token t1): column 'speed_mps' is null"),
            std::string::npos)
      << batch.status().message();
  const std::string token = ClipsWithANull("null_token.arrow", "token");
  auto tokens = ClipsReader::Open(token);
  ASSERT_TRUE(tokens.ok());
  auto token_batch = (*tokens)->ReadBatch(0);
  ASSERT_FALSE(token_batch.ok()) << "a null token was read as \"\"";
  EXPECT_NE(token_batch.status().message().find("row 1: column 'token' is null"), std::string::npos)
      << token_batch.status().message();
  // The row-aligned kinds too: a null token in a commands shard.
  const std::string commands = TempPath("null_token_commands.arrow");
  const shard::DeclaredSchema* kind = shard::FindDeclaredSchema("commands").value();
  shard::Schema schema = kind->ToSchema();
  kind->BaseMetadata("test").StampOnto(&schema);
  auto w = shard::ShardWriter::Open(commands, schema);
  ASSERT_TRUE(w.ok());
  auto& b = (*w)->builder();
  ASSERT_TRUE(b.column<shard::StringBuilder>("token").Append("t0").ok());
  b.column<shard::StringBuilder>("token").AppendNull();
  for (int i = 0; i < 2; ++i) ASSERT_TRUE(b.column<shard::StringBuilder>("command").Append("Keep_Straight").ok());
  ASSERT_TRUE((*w)->EndRows(2).ok());
  ASSERT_TRUE((*w)->Finish().ok());
  auto read = ReadTokenStrings(commands, "commands", "command");
  ASSERT_FALSE(read.ok());
  EXPECT_NE(read.status().message().find("row 1: column 'token' is null"), std::string::npos) << read.status().message();
}

// Every column the slicer writes is declared, with the declared type; the declared required
// columns alone make ToSchema(), which other writers start from.
TEST(ClipsWriter, WritesEveryDeclaredColumnWithItsDeclaredType) {
  ClipsWriterOptions options;
  for (int c = 0; c < kNumOptionalColumns; ++c) options.columns.push_back(static_cast<ClipsColumn>(c));
  auto meta = ClipsWriter::Metadata("test");
  ASSERT_TRUE(meta.ok());
  auto schema = ClipsWriter::MakeSchema(options, *meta);
  ASSERT_TRUE(schema.ok());
  const shard::DeclaredSchema* declared = shard::FindDeclaredSchema("clips").value();
  ASSERT_EQ(schema->fields.size(), declared->columns.size());
  int required = 0;
  for (size_t i = 0; i < declared->columns.size(); ++i) {
    const shard::DeclaredColumn& c = declared->columns[i];
    EXPECT_EQ(schema->fields[i].name, c.name);
    EXPECT_TRUE(schema->fields[i].type.Equals(c.type)) << c.name << ": " << schema->fields[i].type.ToString();
    EXPECT_EQ(schema->fields[i].nullable, c.nullable) << c.name;
    required += c.optional ? 0 : 1;
  }
  EXPECT_EQ(required, kNumRequiredColumns);
  EXPECT_EQ(declared->ToSchema().fields.size(), static_cast<size_t>(kNumRequiredColumns));
  for (int c = 0; c < kNumOptionalColumns; ++c) {
    EXPECT_TRUE(declared->FindColumn(ClipsColumnName(static_cast<ClipsColumn>(c)))->optional);
  }
}

TEST(ClipsWriter, RoundTripsARowThroughTheReader) {
  const std::string path = TempPath("round_trip.arrow");
  ClipsWriterOptions options;
  for (int c = 0; c < kNumOptionalColumns; ++c) options.columns.push_back(static_cast<ClipsColumn>(c));
  auto writer = ClipsWriter::Open(path, options, ClipsWriter::Metadata("test").value());
  ASSERT_TRUE(writer.ok()) << writer.status().ToString();
  const test_common::ClipsShardRow r = Row("a", 1);
  const double pose[kPoseWidth] = {1, 2, 3, 1, 0, 0, 0};
  const std::vector<std::optional<std::string_view>> cameras = {"0", std::nullopt, "2", "front", "4", "5"};
  ClipsAgent agent;
  agent.frame = 3;
  agent.instance_token = "inst";
  agent.yaw = 0.25;
  ClipsRow row;
  row.token = "a";
  row.scene_name = "scene-0001";
  row.wp_past = r.wp_past.data();
  row.wp_future = r.wp_future.data();
  row.accel_mps2 = r.accel_mps2.data();
  row.ego_state_source = "ego_pose";
  row.scene_token = "st";
  row.ego_pose_world = pose;
  row.lidar_path = "samples/LIDAR_TOP/x.bin";
  row.keyframe_time_s = r.keyframe_time_s.data();
  row.image_paths = cameras;
  row.cam_intrinsic = r.cam_intrinsic.data();
  row.cam_extrinsic = r.cam_extrinsic.data();
  row.agents = {&agent, 1};
  // A keyframe-protocol sample: 3 of the 4 past keyframes, 6 of the 12 future ones.
  uint8_t valid[kKeyframeTimeWidth] = {0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0};
  row.keyframe_valid = valid;
  ASSERT_TRUE((*writer)->Append(row).ok());
  ASSERT_TRUE((*writer)->Finish().ok());

  auto refusing = ClipsReader::Open(path);
  ASSERT_TRUE(refusing.ok()) << refusing.status().ToString();
  const Status refused = (*refusing)->ReadBatch(0).status();
  EXPECT_NE(refused.message().find("row 0 (token a) holds 3 of the 4 past and 6 of the 12 future keyframes"),
            std::string::npos)
      << refused.ToString();
  auto reader = ClipsReader::Open(path);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  (*reader)->AcceptPartialClips();
  auto batch = (*reader)->ReadBatch(0);
  ASSERT_TRUE(batch.ok()) << batch.status().ToString();
  EXPECT_EQ(batch->ego_state_source[0], "ego_pose");
  EXPECT_EQ((*batch->scene_token)[0], "st");
  EXPECT_FALSE(batch->location->IsValid(0));
  EXPECT_EQ(batch->ego_pose_world->at(0, 2), 3);
  EXPECT_EQ((*batch->lidar_path)[0], "samples/LIDAR_TOP/x.bin");
  EXPECT_EQ(batch->keyframe_time_s->at(0, kKeyframeTimeWidth - 1), 6.0);
  EXPECT_FALSE(batch->image_paths->camera(0, 1).has_value());
  EXPECT_EQ(batch->image_paths->camera(0, kCamFront), "front");
  EXPECT_EQ(batch->agents->frame[0], 3);
  EXPECT_EQ(batch->agents->instance_token[0], "inst");
  EXPECT_EQ(batch->agents->yaw[0], 0.25);
  EXPECT_EQ(batch->keyframe_valid->PastHeld(0), 3);
  EXPECT_EQ(batch->keyframe_valid->FutureHeld(0), 6);
  for (int k = 0; k < kKeyframeTimeWidth; ++k) EXPECT_EQ(batch->keyframe_valid->valid(0, k), valid[k] == 1) << k;
}

TEST(RowShards, ReadsTokenStringsAndNamesTheFirstMisalignedRow) {
  const std::string path = TempPath("reasons.arrow");
  const shard::DeclaredSchema* reasons = shard::FindDeclaredSchema("reasons").value();
  shard::Schema schema = reasons->ToSchema();
  reasons->BaseMetadata("test").StampOnto(&schema);
  auto w = shard::ShardWriter::Open(path, schema);
  ASSERT_TRUE(w.ok());
  for (const char* token : {"a", "c"}) {
    ASSERT_TRUE((*w)->column<shard::StringBuilder>("token").Append(token).ok());
    ASSERT_TRUE((*w)->column<shard::StringBuilder>("text").Append(std::string("text of ") + token).ok());
    ASSERT_TRUE((*w)->EndRows(1).ok());
  }
  ASSERT_TRUE((*w)->Finish().ok());
  auto t = ReadTokenStrings(path, "reasons", "text");
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_EQ(t->values[1], "text of c");
  EXPECT_TRUE(CheckRowAligned({"a", "c"}, "clips.arrow", t->tokens, path).ok());
  const Status st = CheckRowAligned({"a", "b"}, "clips.arrow", t->tokens, path);
  EXPECT_EQ(st.message(), "row 1: token c in " + path + " but b in clips.arrow: shards are not row-aligned");
  const Status rows = CheckRowAligned({"a"}, "clips.arrow", t->tokens, path);
  EXPECT_EQ(rows.message(), path + " has 2 rows but clips.arrow has 1: shards of one run must be row-aligned");
  EXPECT_FALSE(ReadTokenStrings(path, "commands", "text").ok());  // declared as reasons
}

}  // namespace
}  // namespace navidrive::clip
