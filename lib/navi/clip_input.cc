#include "navi/clip_input.h"

#include "clip/clips_shard.h"
#include "clip/row_shards.h"
#include "command/command.h"
#include "command/commands_shard.h"

namespace navidrive::navi {
namespace {

void ReadAgents(const clip::AgentsView& a, int64_t i, ClipInput* clip) {
  clip->has_agents = true;
  if (!a.list.IsValid(i)) return;
  for (int64_t k = a.list.begin(i); k < a.list.end(i); ++k) {
    Agent agent;
    agent.frame = a.frame[k];
    agent.instance_token = std::string(a.instance_token[k]);
    agent.category = std::string(a.category[k]);
    agent.x = a.x[k], agent.y = a.y[k], agent.z = a.z[k];
    agent.width = a.width[k], agent.length = a.length[k], agent.height = a.height[k];
    agent.yaw = a.yaw[k];
    agent.visibility = a.visibility[k];
    clip->agents.push_back(std::move(agent));
  }
}

// A row holds one path per camera, or none (a released record without images).
Status ReadImagePaths(const clip::ClipsBatch& b, int64_t i, const std::string& path, ClipInput* clip) {
  const clip::ImagePathsView& images = *b.image_paths;
  const int64_t n = images.size(i);
  if (n == 0) return Status::Ok();
  if (n != kNumCameras) {
    return Status::InvalidData("{}: row {} (token {}): image_paths has {} entries, expected {}", path, clip->row,
                               clip->token, n, kNumCameras);
  }
  for (int k = 0; k < kNumCameras; ++k) {
    if (auto p = images.camera(i, k)) clip->image_paths[k] = std::string(*p);
  }
  return Status::Ok();
}

Status ReadClip(const clip::ClipsBatch& b, int64_t i, const std::string& path, ClipInput* c) {
  c->row = b.first_row + i;
  c->token = std::string(b.token[i]);
  c->scene_name = std::string(b.scene_name[i]);
  std::copy(b.wp_past.row(i), b.wp_past.row(i) + clip::kPastWidth, c->wp_past.begin());
  std::copy(b.wp_future.row(i), b.wp_future.row(i) + clip::kFutureWidth, c->wp_future.begin());
  c->speed_mps = b.speed_mps[i];
  c->accel_mps2 = {b.accel_mps2.at(i, 0), b.accel_mps2.at(i, 1)};
  c->yaw_rate_rps = b.yaw_rate_rps[i];
  if (b.image_paths) NAVI_RETURN_IF_ERROR(ReadImagePaths(b, i, path, c));
  if (b.agents) ReadAgents(*b.agents, i, c);
  return Status::Ok();
}

// Commands from the row-aligned commands shard, or from the endpoint rule.
Status AssignCommands(const ClipLoadOptions& o, LoadedClips* out) {
  if (o.commands_path.empty()) {
    const command::Thresholds thresholds;
    for (ClipInput& c : out->clips) {
      c.command = command::ClassifyEndpoint(c.wp_future[clip::kEndpointX], c.wp_future[clip::kEndpointY], thresholds);
    }
    out->command_source = "endpoint rule";
    return Status::Ok();
  }
  NAVI_ASSIGN_OR_RETURN(command::CommandRows commands, command::ReadCommands(o.commands_path));
  if (static_cast<int64_t>(commands.tokens.size()) != out->total_rows) {
    return Status::InvalidData("{} has {} rows but {} has {}: shards of one run must be row-aligned", o.commands_path,
                               commands.tokens.size(), o.clips_path, out->total_rows);
  }
  for (ClipInput& c : out->clips) {
    if (commands.tokens[c.row] != c.token) {
      return Status::InvalidData("row {}: token {} in {} but {} in {}: shards are not row-aligned", c.row, c.token,
                                 o.clips_path, commands.tokens[c.row], o.commands_path);
    }
    c.command = commands.commands[c.row];
  }
  out->command_source = "commands shard";
  return Status::Ok();
}

}  // namespace

Result<LoadedClips> LoadClips(const ClipLoadOptions& o) {
  NAVI_ASSIGN_OR_RETURN(auto reader, clip::ClipsReader::Open(o.clips_path));
  LoadedClips out;
  out.total_rows = reader->num_rows();
  const int64_t row_begin = std::min(o.row_begin, out.total_rows);
  const int64_t row_end = o.row_end < 0 ? out.total_rows : std::min(o.row_end, out.total_rows);
  out.clips.resize(static_cast<size_t>(std::max<int64_t>(0, row_end - row_begin)));
  int64_t first = 0;
  for (int b = 0; b < reader->num_batches(); ++b) {
    const int64_t n = reader->batch_rows(b);
    const bool outside = first + n <= row_begin || first >= row_end;
    first += n;
    if (outside) continue;
    NAVI_ASSIGN_OR_RETURN(clip::ClipsBatch batch, reader->ReadBatch(b));
    for (int64_t i = 0; i < n; ++i) {
      const int64_t row = batch.first_row + i;
      if (row < row_begin || row >= row_end) continue;
      NAVI_RETURN_IF_ERROR(ReadClip(batch, i, o.clips_path, &out.clips[row - row_begin]));
    }
  }
  NAVI_RETURN_IF_ERROR(AssignCommands(o, &out));
  return out;
}

}  // namespace navidrive::navi
