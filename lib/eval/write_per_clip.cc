// per_clip.arrow: the declared metrics schema plus the scored candidate and the collision bits.
#include <filesystem>

#include <nlohmann/json.hpp>

#include "eval/internal/params_json.h"
#include "eval/internal/report_writers.h"
#include "shard/declared.h"
#include "shard/writer.h"

namespace navidrive::eval {

namespace {

Result<shard::Schema> PerClipSchema(const EvalOptions& o) {
  NAVI_ASSIGN_OR_RETURN(const shard::DeclaredSchema* declared, shard::FindDeclaredSchema("metrics"));
  shard::Schema schema = declared->ToSchema();
  schema.fields.push_back({"selected_candidate", shard::DataType::Int32(), false,
                           {{"description", "index of the scored candidate (0 for single)"}}});
  schema.fields.push_back({"collision_mask", shard::DataType::Int32(), true,
                           {{"description", "bit i: the scored trajectory's ego box overlaps an agent at waypoint i; "
                                            "null without agents"}}});
  schema.fields.push_back({"gt_collision_mask", shard::DataType::Int32(), true,
                           {{"description", "bit i: the ground truth's ego box overlaps an agent at waypoint i (these "
                                            "steps are masked in the collision rate); null without agents"}}});
  shard::ShardMetadata meta = declared->BaseMetadata("eval-l2");
  nlohmann::ordered_json params;
  params["min_by"] = std::string(MinRuleName(o.min_by));
  params["k"] = o.k;
  params["failure_threshold_m"] = o.failure_threshold_m;
  meta.params_json = ParamsJsonText(params);
  meta.StampOnto(&schema);
  return schema;
}

Status AppendRow(shard::ShardWriter& w, const Entry& e, size_t i, const ReportModel& model) {
  const ClipTable& clips = model.inputs.clips;
  NAVI_RETURN_IF_ERROR(w.column<shard::StringBuilder>("token").Append(clips.tokens[e.clip_rows[i]]));
  NAVI_RETURN_IF_ERROR(w.column<shard::StringBuilder>("model").Append(e.name));
  NAVI_RETURN_IF_ERROR(w.column<shard::StringBuilder>("selection").Append(e.selection_label));
  w.column<shard::FixedSizeListBuilder>("l2_m").AppendValues(e.scores[i].l2_m.data());
  w.column<shard::NumericBuilder<double>>("ade_m").Append(e.scores[i].ade_m);
  w.column<shard::NumericBuilder<double>>("fde_m").Append(e.scores[i].fde_m);
  w.column<shard::NumericBuilder<int32_t>>("selected_candidate").Append(e.scores[i].selected);
  auto& cm = w.column<shard::NumericBuilder<int32_t>>("collision_mask");
  auto& gm = w.column<shard::NumericBuilder<int32_t>>("gt_collision_mask");
  if (clips.has_agents) {
    cm.Append(e.collision[i]);
    gm.Append(model.gt_collision[e.clip_rows[i]]);
  } else {
    cm.AppendNull();
    gm.AppendNull();
  }
  return w.EndRows(1);
}

}  // namespace

Status WritePerClip(const ReportModel& model, const EvalOptions& o) {
  NAVI_ASSIGN_OR_RETURN(const shard::Schema schema, PerClipSchema(o));
  const std::string path = (std::filesystem::path(o.out_dir) / "per_clip.arrow").string();
  NAVI_ASSIGN_OR_RETURN(auto writer, shard::ShardWriter::Open(path, schema));
  for (const Entry& e : model.entries) {
    for (size_t i = 0; i < e.clip_rows.size(); ++i) NAVI_RETURN_IF_ERROR(AppendRow(*writer, e, i, model));
  }
  return writer->Finish();
}

}  // namespace navidrive::eval
