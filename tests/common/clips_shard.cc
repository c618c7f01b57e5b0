#include "common/clips_shard.h"

#include "shard/declared.h"
#include "shard/writer.h"

namespace navidrive::test_common {

Result<shard::Schema> ClipsShardSchema(const ClipsShardColumns& columns) {
  using shard::DataType;
  using shard::Field;
  NAVI_ASSIGN_OR_RETURN(const shard::DeclaredSchema* declared, shard::FindDeclaredSchema("clips"));
  shard::Schema s = declared->ToSchema();
  if (columns.image_paths) {
    s.fields.push_back(Field{"image_paths", DataType::FixedSizeList(DataType::Utf8(), 6, true), false, {}});
  }
  if (columns.calibration) {
    s.fields.push_back(Field{"cam_intrinsic", DataType::FixedSizeList(DataType::Float64(), 54, false), false, {}});
    s.fields.push_back(Field{"cam_extrinsic", DataType::FixedSizeList(DataType::Float64(), 42, false), false, {}});
  }
  if (columns.agents) {
    std::vector<Field> f = {
        {"frame", DataType::Int8(), false, {}},     {"instance_token", DataType::Utf8(), false, {}},
        {"category", DataType::Utf8(), false, {}},  {"x", DataType::Float64(), false, {}},
        {"y", DataType::Float64(), false, {}},      {"z", DataType::Float64(), false, {}},
        {"width", DataType::Float64(), false, {}},  {"length", DataType::Float64(), false, {}},
        {"height", DataType::Float64(), false, {}}, {"yaw", DataType::Float64(), false, {}},
        {"visibility", DataType::Int8(), false, {}},
    };
    s.fields.push_back(Field{"agents", DataType::List(DataType::Struct(std::move(f)), false), false, {}});
  }
  if (columns.keyframe_times) {
    s.fields.push_back(Field{"keyframe_time_s", DataType::FixedSizeList(DataType::Float64(), columns.keyframe_time_width, false),
                             false, {}});
  }
  declared->BaseMetadata(columns.producer).StampOnto(&s);
  return s;
}

namespace {

Status AppendRow(shard::ShardWriter& w, const ClipsShardRow& c, const ClipsShardColumns& columns) {
  NAVI_RETURN_IF_ERROR(w.column<shard::StringBuilder>("token").Append(c.token));
  NAVI_RETURN_IF_ERROR(w.column<shard::StringBuilder>("scene_name").Append(c.scene_name));
  w.column<shard::NumericBuilder<int64_t>>("timestamp_us").Append(c.timestamp_us);
  w.column<shard::FixedSizeListBuilder>("wp_past").AppendValues(c.wp_past.data());
  w.column<shard::FixedSizeListBuilder>("wp_future").AppendValues(c.wp_future.data());
  w.column<shard::NumericBuilder<double>>("speed_mps").Append(c.speed_mps);
  w.column<shard::FixedSizeListBuilder>("accel_mps2").AppendValues(c.accel_mps2.data());
  w.column<shard::NumericBuilder<double>>("yaw_rate_rps").Append(c.yaw_rate_rps);
  NAVI_RETURN_IF_ERROR(w.column<shard::StringBuilder>("ego_state_source").Append(c.ego_state_source));
  if (columns.image_paths) {
    auto& images = w.column<shard::FixedSizeListBuilder>("image_paths");
    images.Append();
    auto& items = images.child_as<shard::StringBuilder>();
    for (const std::string& p : c.image_paths) {
      if (p.empty()) {
        items.AppendNull();
      } else {
        NAVI_RETURN_IF_ERROR(items.Append(p));
      }
    }
  }
  if (columns.calibration) {
    w.column<shard::FixedSizeListBuilder>("cam_intrinsic").AppendValues(c.cam_intrinsic.data());
    w.column<shard::FixedSizeListBuilder>("cam_extrinsic").AppendValues(c.cam_extrinsic.data());
  }
  if (columns.agents) {
    auto& list = w.column<shard::ListBuilder>("agents");
    list.Append();
    auto& st = list.child_as<shard::StructBuilder>();
    for (const ClipsShardAgent& a : c.agents) {
      st.Append();
      st.child_as<shard::NumericBuilder<int8_t>>(0).Append(static_cast<int8_t>(a.frame));
      NAVI_RETURN_IF_ERROR(st.child_as<shard::StringBuilder>(1).Append(a.instance_token));
      NAVI_RETURN_IF_ERROR(st.child_as<shard::StringBuilder>(2).Append(a.category));
      st.child_as<shard::NumericBuilder<double>>(3).Append(a.x);
      st.child_as<shard::NumericBuilder<double>>(4).Append(a.y);
      st.child_as<shard::NumericBuilder<double>>(5).Append(a.z);
      st.child_as<shard::NumericBuilder<double>>(6).Append(a.width);
      st.child_as<shard::NumericBuilder<double>>(7).Append(a.length);
      st.child_as<shard::NumericBuilder<double>>(8).Append(a.height);
      st.child_as<shard::NumericBuilder<double>>(9).Append(a.yaw);
      st.child_as<shard::NumericBuilder<int8_t>>(10).Append(static_cast<int8_t>(a.visibility));
    }
  }
  if (columns.keyframe_times) {
    w.column<shard::FixedSizeListBuilder>("keyframe_time_s").AppendValues(c.keyframe_time_s.data());
  }
  return w.EndRows(1);
}

}  // namespace

Status WriteClipsShard(const std::string& path, const std::vector<ClipsShardRow>& rows,
                       const ClipsShardColumns& columns) {
  NAVI_ASSIGN_OR_RETURN(shard::Schema schema, ClipsShardSchema(columns));
  NAVI_ASSIGN_OR_RETURN(auto w, shard::ShardWriter::Open(path, schema));
  for (size_t i = 0; i < rows.size(); ++i) {
    Status st = AppendRow(*w, rows[i], columns);
    if (!st.ok()) {
      return Status(st.code(), "test clips shard " + path + ", row " + std::to_string(i) + " (token " + rows[i].token +
                                   "): " + st.message());
    }
  }
  return w->Finish();
}

}  // namespace navidrive::test_common
