// nusc-synth: a complete, valid nuScenes v1.0 dataroot made up from scratch — all 13 tables,
// CAN bus `pose` and `vehicle_monitor` files, and small JPEGs of the six cameras at every keyframe
// rendered from the scene (road, agents) with realistic calibration. Scenes cycle through
// straight driving, left and right turns, stops, starts, car following and lane changes, with
// parked and moving vehicles, pedestrians, cyclists and barriers. Deterministic by seed.
//
// Not written (no stage reads them): lidar/radar point files, sweep images and map rasters; the
// tables still reference them as the real dataset does.
#pragma once

#include <cstdint>
#include <string>

#include "util/status.h"

namespace navidrive::synth {

struct SynthOptions {
  std::string out_dir;           // must not exist yet (or --overwrite)
  std::string preset = "mini";   // mini: v1.0-mini scene names; trainval: the 850 official names
  int num_scenes = -1;           // -1: the preset's (mini 10, trainval 850)
  uint64_t seed = 0;
  int samples_per_scene = 40;    // keyframes (2 Hz); nuScenes scenes have ~40
  int agents_per_scene = -1;     // -1: the preset's (mini 14, trainval 76)
  int images = -1;               // -1: the preset's (mini yes, trainval no); 0 / 1 to force
  int image_width = 320;
  int image_height = 180;
  int jpeg_quality = 80;
  bool sweeps = true;            // non-keyframe sample_data rows at the sensors' rates
  bool can_bus = true;
  bool overwrite = false;
  // Share of scenes (0..1) that approach a traffic light, half red (the ego stops at the line),
  // half green (it drives on); the others cycle through the kinds as before. With a share > 0 the
  // category table gains static_object.traffic_light.{red,green} and the dataroot gains
  // traffic_lights.csv: per keyframe of those scenes, the light's colour, its distance along the
  // path (negative once passed), the ego's speed, and whether a red light's braking has begun.
  double traffic_lights = 0;
  Status Check() const;
};

struct SynthStats {
  int64_t scenes = 0, samples = 0, sample_data = 0, ego_poses = 0, annotations = 0, instances = 0, images = 0,
          can_messages = 0;
  std::string version;
};

// Writes the dataroot into a temporary sibling directory and renames it onto out_dir at the end,
// so a killed run never leaves a partial dataroot under the final name.
Status RunSynth(const SynthOptions& options, SynthStats* stats = nullptr);

}  // namespace navidrive::synth
