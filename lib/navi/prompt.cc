#include "navi/prompt.h"

#include <filesystem>
#include <map>

#include <fmt/core.h>

#include "util/file.h"
#include "util/hash.h"

namespace navidrive::navi {

namespace embedded {
extern const char kSystemPrompt[];
extern const char kUserPrompt[];
}  // namespace embedded

namespace {

const char* const kPlaceholders[] = {"speed_mps", "speed_kmh",   "accel_x_mps2", "accel_y_mps2", "yaw_rate_rps",
                                     "wp_past",   "command",     "command_text", "camera_order", "images"};
// The placeholder marks, named so that no message spells them out with doubled fmt braces.
constexpr std::string_view kOpen = "{{";
constexpr std::string_view kClose = "}}";
constexpr std::string_view kImages = "images";

bool IsKnown(std::string_view name) {
  for (const char* p : kPlaceholders) {
    if (name == p) return true;
  }
  return false;
}

std::string KnownList() {
  std::string out;
  for (const char* p : kPlaceholders) out += (out.empty() ? "" : ", ") + std::string(p);
  return out;
}

// Replaces every {{name}} with values[name]; {{images}} is left in place.
Result<std::string> Substitute(std::string_view tmpl, const std::map<std::string, std::string>& values,
                               const char* which) {
  std::string out;
  size_t pos = 0;
  while (true) {
    const size_t open = tmpl.find(kOpen, pos);
    if (open == std::string_view::npos) break;
    const size_t close = tmpl.find(kClose, open + 2);
    if (close == std::string_view::npos) {
      return Status::InvalidData("{} prompt template: '{}' at offset {} is never closed", which, kOpen, open);
    }
    const std::string name(tmpl.substr(open + 2, close - open - 2));
    out.append(tmpl.substr(pos, open - pos));
    auto it = values.find(name);
    if (it != values.end()) {
      out += it->second;
    } else if (name == kImages) {
      out += fmt::format("{}{}{}", kOpen, kImages, kClose);
    } else {
      return Status::InvalidData("{} prompt template: unknown placeholder {}{}{} (known: {})", which, kOpen, name,
                                 kClose, KnownList());
    }
    pos = close + 2;
  }
  out.append(tmpl.substr(pos));
  return out;
}

std::string CameraName(int prompt_index) {
  return kClipCameraOrder[kPromptCameraOrder[prompt_index]];
}

}  // namespace

std::string_view CommandText(command::Command command) {
  switch (command) {
    case command::Command::kHardLeft: return "turn left";
    case command::Command::kSlightLeft: return "bear slightly left";
    case command::Command::kKeepStraight: return "keep straight";
    case command::Command::kSlightRight: return "bear slightly right";
    case command::Command::kHardRight: return "turn right";
    case command::Command::kDecelerateStop: return "decelerate and stop";
  }
  return "keep straight";
}

PromptTemplates PromptTemplates::Embedded() { return {embedded::kSystemPrompt, embedded::kUserPrompt, "embedded"}; }

Result<PromptTemplates> PromptTemplates::FromDir(const std::string& dir) {
  PromptTemplates t;
  NAVI_ASSIGN_OR_RETURN(t.system, ReadFileToString(dir + "/system.txt"));
  NAVI_ASSIGN_OR_RETURN(t.user, ReadFileToString(dir + "/user.txt"));
  t.source = dir;
  NAVI_RETURN_IF_ERROR(t.Validate());
  return t;
}

Result<PromptTemplates> PromptTemplates::Load(const std::string& dir) {
  if (!dir.empty()) return FromDir(dir);
  PromptTemplates t = Embedded();
  NAVI_RETURN_IF_ERROR(t.Validate());
  return t;
}

Status PromptTemplates::Validate() const {
  using Entry = std::pair<const std::string*, const char*>;
  for (const auto& [text, which] : {Entry{&system, "system"}, Entry{&user, "user"}}) {
    size_t pos = 0;
    while ((pos = text->find(kOpen, pos)) != std::string::npos) {
      const size_t close = text->find(kClose, pos + 2);
      if (close == std::string::npos) {
        return Status::InvalidData("{} prompt ({}): '{}' at offset {} is never closed", which, source, kOpen, pos);
      }
      const std::string name = text->substr(pos + 2, close - pos - 2);
      if (!IsKnown(name)) {
        return Status::InvalidData("{} prompt ({}): unknown placeholder {}{}{}", which, source, kOpen, name, kClose);
      }
      if (name == kImages && text == &system) {
        return Status::InvalidData("system prompt ({}): {}{}{} belongs in the user prompt", source, kOpen, kImages,
                                   kClose);
      }
      pos = close + 2;
    }
  }
  return Status::Ok();
}

std::string PromptTemplates::Hash() const {
  Hasher h;
  h.Update(system);
  h.Update(std::string_view("\0", 1));
  h.Update(user);
  return h.HexDigest();
}

Result<RenderedPrompt> RenderPrompt(const PromptTemplates& t, const ClipInput& c) {
  std::string past;
  for (int i = 0; i < 4; ++i) {
    past += fmt::format("{}(t = {:.1f} s: x = {:.2f} m, y = {:.2f} m, yaw = {:.2f} rad)", i ? ", " : "",
                        -2.0 + 0.5 * i, c.wp_past[3 * i], c.wp_past[3 * i + 1], c.wp_past[3 * i + 2]);
  }
  std::string order;
  for (int i = 0; i < kNumCameras; ++i) order += (i ? ", " : "") + CameraName(i);
  const std::map<std::string, std::string> values = {
      {"speed_mps", fmt::format("{:.2f}", c.speed_mps)},
      {"speed_kmh", fmt::format("{:.1f}", c.speed_mps * 3.6)},
      {"accel_x_mps2", fmt::format("{:.2f}", c.accel_mps2[0])},
      {"accel_y_mps2", fmt::format("{:.2f}", c.accel_mps2[1])},
      {"yaw_rate_rps", fmt::format("{:.3f}", c.yaw_rate_rps)},
      {"wp_past", past},
      {"command", std::string(command::CommandName(c.command))},
      {"command_text", std::string(CommandText(c.command))},
      {"camera_order", order},
  };
  RenderedPrompt r;
  NAVI_ASSIGN_OR_RETURN(r.system, Substitute(t.system, values, "system"));
  NAVI_ASSIGN_OR_RETURN(std::string user, Substitute(t.user, values, "user"));
  const size_t at = user.find(fmt::format("{}{}{}", kOpen, kImages, kClose));
  if (at == std::string::npos) {
    r.user_after_images = std::move(user);
  } else {
    r.user_before_images = user.substr(0, at);
    r.user_after_images = user.substr(at + kOpen.size() + kImages.size() + kClose.size());
  }
  for (int i = 0; i < kNumCameras; ++i) {
    r.camera_names.push_back(CameraName(i));
    r.image_paths.push_back(c.image_paths[kPromptCameraOrder[i]]);
  }
  return r;
}

}  // namespace navidrive::navi
