// The Navigator prompt: a system and a user template (pipelines/prompts/*.txt, compiled in; a
// --prompts DIR with system.txt and user.txt overrides them), rendered from a clip's ego state,
// past trajectory and command, with the 6 camera images placed where the user template says
// {{images}}, in the order FRONT_LEFT, FRONT, FRONT_RIGHT, BACK_RIGHT, BACK, BACK_LEFT.
//
// Placeholders: {{speed_mps}} {{speed_kmh}} {{accel_x_mps2}} {{accel_y_mps2}} {{yaw_rate_rps}}
// {{wp_past}} {{command}} {{command_text}} {{camera_order}} {{images}}. An unknown {{name}} is an
// error when the template is loaded, so a typo does not reach the model.
#pragma once

#include <string>
#include <vector>

#include "command/command.h"
#include "navi/clip_input.h"
#include "util/status.h"

namespace navidrive::navi {

struct PromptTemplates {
  std::string system;
  std::string user;
  std::string source;  // "embedded" or the directory

  static PromptTemplates Embedded();
  static Result<PromptTemplates> FromDir(const std::string& dir);
  // FromDir(dir), or the embedded templates (validated) when dir is empty: what a run loads once.
  static Result<PromptTemplates> Load(const std::string& dir);
  Status Validate() const;
  std::string Hash() const;
};

struct RenderedPrompt {
  std::string system;
  std::string user_before_images;
  std::string user_after_images;
  std::vector<std::string> camera_names;  // in prompt order, e.g. CAM_FRONT_LEFT
  std::vector<std::string> image_paths;   // in prompt order, relative to the dataroot; empty for absent cameras
};

Result<RenderedPrompt> RenderPrompt(const PromptTemplates& templates, const ClipInput& clip);

// Human text of a command: "Keep_Straight" -> "keep straight".
std::string_view CommandText(command::Command command);

}  // namespace navidrive::navi
