// nusc-synth: write a synthetic nuScenes v1.0 dataroot (tables, CAN bus, camera JPEGs).
#include "synth/synth.h"
#include "util/cli.h"

using namespace navidrive;

int main(int argc, char** argv) {
  cli::Tool tool("nusc-synth",
                 "Write a complete synthetic nuScenes v1.0 dataroot: the 13 tables, CAN bus pose and vehicle_monitor "
                 "files, and small CAM_* JPEGs rendered from each scene (road, agents) with realistic calibration. "
                 "Scenes cycle through cruising, left/right turns, stops, starts, car following and lane changes. "
                 "Deterministic by seed: the same flags give the same bytes.\n"
                 "Examples:\n"
                 "  nusc-synth --out fixtures/nusc-mini --scenes 10 --seed 0          # v1.0-mini names, with images\n"
                 "  nusc-synth --out /data/synth-trainval --preset trainval           # 850 scenes, real table sizes");
  synth::SynthOptions o;
  auto& app = tool.app();
  app.add_option("--out", o.out_dir, "Dataroot to create (must not exist unless --overwrite)")->required();
  app.add_option("--scenes", o.num_scenes, "Number of scenes (-1: the preset's: mini 10, trainval 850)")
      ->capture_default_str();
  app.add_option("--seed", o.seed, "Random seed")->capture_default_str();
  app.add_option("--preset", o.preset, "mini (v1.0-mini scene names) or trainval (the official 850 names and table sizes)")
      ->capture_default_str()
      ->check(CLI::IsMember({"mini", "trainval"}));
  app.add_option("--samples-per-scene", o.samples_per_scene, "Keyframes per scene (2 Hz)")->capture_default_str();
  app.add_option("--agents", o.agents_per_scene, "Agents per scene (-1: the preset's: mini 14, trainval 76)")
      ->capture_default_str();
  app.add_option("--images", o.images, "Render camera JPEGs at keyframes: 1 yes, 0 no, -1 the preset's (mini yes)")
      ->capture_default_str();
  app.add_option("--image-width", o.image_width, "JPEG width in pixels")->capture_default_str();
  app.add_option("--image-height", o.image_height, "JPEG height in pixels")->capture_default_str();
  app.add_option("--jpeg-quality", o.jpeg_quality, "JPEG quality 1..100")->capture_default_str();
  app.add_flag("--sweeps,!--no-sweeps", o.sweeps, "Write non-keyframe sample_data rows at the sensors' rates")
      ->capture_default_str();
  app.add_flag("--can-bus,!--no-can-bus", o.can_bus, "Write CAN bus pose and vehicle_monitor files")->capture_default_str();
  app.add_option("--traffic-lights", o.traffic_lights,
                 "Share of scenes (0..1) approaching a traffic light, half turning red (a second later the ego brakes to "
                 "stop at the line), half staying green (it drives on); their keyframes are listed in "
                 "DATAROOT/traffic_lights.csv")
      ->capture_default_str();
  app.add_flag("--overwrite", o.overwrite, "Replace --out if it exists");
  tool.SetMainBody([&]() -> Status {
    NAVI_RETURN_IF_ERROR(o.Check());
    return synth::RunSynth(o);
  });
  return tool.Run(argc, argv);
}
