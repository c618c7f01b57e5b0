// Small hand-made clips and predictions shards for the eval and viz tests.
#pragma once

#include <unistd.h>

#include <filesystem>

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "common/clips_shard.h"
#include "shard/declared.h"
#include "shard/writer.h"
#include "util/status.h"

namespace navidrive::eval::testing {

struct TestAgent {
  int frame = 0;
  double x = 0, y = 0, z = 0.8, width = 1.8, length = 4.5, height = 1.6, yaw = 0;
};

struct TestClip {
  std::string token;
  std::string scene = "scene-0001";
  std::array<double, 24> gt{};  // x, y per waypoint
  double speed = 0, accel_x = 0, accel_y = 0, yaw_rate = 0;
  std::vector<TestAgent> agents;
  std::string cam_front;  // image path relative to the dataroot
  // Written as keyframe_time_s (after the nominal past times) when WriteTestClips gets keyframe_times.
  std::array<double, 12> future_time_s{0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0};
};

// The clips declared columns, plus agents (and the camera columns when `cameras`), through the
// shared builder (tests/common/clips_shard.h).
inline Status WriteTestClips(const std::string& path, const std::vector<TestClip>& clips, bool agents = true,
                             bool cameras = false, bool keyframe_times = false) {
  std::vector<test_common::ClipsShardRow> rows;
  for (const TestClip& c : clips) {
    test_common::ClipsShardRow r;
    r.token = c.token;
    r.scene_name = c.scene;
    for (int i = 0; i < 12; ++i) {
      r.wp_future[3 * i] = c.gt[2 * i];
      r.wp_future[3 * i + 1] = c.gt[2 * i + 1];
    }
    r.speed_mps = c.speed;
    r.accel_mps2 = {c.accel_x, c.accel_y};
    r.yaw_rate_rps = c.yaw_rate;
    r.image_paths[3] = c.cam_front;  // CAM_FRONT; the other cameras null
    std::copy(c.future_time_s.begin(), c.future_time_s.end(), r.keyframe_time_s.begin() + 4);
    // CAM_FRONT-like calibration for every camera: 1266 px focal length, 1.5 m high, looking forward.
    for (int k = 0; k < 6; ++k) {
      const double k9[9] = {1266.4, 0, 816.3, 0, 1266.4, 491.5, 0, 0, 1};
      const double e7[7] = {1.70, 0.0, 1.51, 0.5, -0.5, 0.5, -0.5};
      std::copy(k9, k9 + 9, r.cam_intrinsic.begin() + 9 * k);
      std::copy(e7, e7 + 7, r.cam_extrinsic.begin() + 7 * k);
    }
    for (const TestAgent& a : c.agents) {
      test_common::ClipsShardAgent sa;
      sa.frame = a.frame;
      sa.x = a.x, sa.y = a.y, sa.z = a.z;
      sa.width = a.width, sa.length = a.length, sa.height = a.height, sa.yaw = a.yaw;
      r.agents.push_back(sa);
    }
    rows.push_back(std::move(r));
  }
  test_common::ClipsShardColumns columns;
  columns.image_paths = cameras;
  columns.calibration = cameras;
  columns.agents = agents;
  columns.keyframe_times = keyframe_times;
  columns.producer = "eval-test";
  return test_common::WriteClipsShard(path, rows, columns);
}

struct TestPrediction {
  std::optional<std::string> token;  // nullopt: null token
  std::vector<std::vector<double>> candidates;  // each normally 24 values
};

// The declared predictions schema (list<fixed_size_list<float64, 24>>) when every candidate has
// 24 values; otherwise list<list<float64>>, which can hold a wrong waypoint count.
inline Status WriteTestPredictions(const std::string& path, const std::vector<TestPrediction>& rows) {
  using shard::DataType;
  bool ragged = false;
  for (const auto& r : rows) {
    for (const auto& c : r.candidates) ragged |= c.size() != 24;
  }
  shard::Schema s;
  NAVI_ASSIGN_OR_RETURN(const shard::DeclaredSchema* declared, shard::FindDeclaredSchema("predictions"));
  if (ragged) {
    s.fields.push_back({"token", DataType::Utf8(), true, {}});
    s.fields.push_back({"waypoints", DataType::List(DataType::List(DataType::Float64())), false, {}});
  } else {
    s = declared->ToSchema();
    s.fields[0].nullable = true;
  }
  declared->BaseMetadata("eval-test").StampOnto(&s);
  NAVI_ASSIGN_OR_RETURN(auto w, shard::ShardWriter::Open(path, s));
  for (const auto& r : rows) {
    auto& tok = w->column<shard::StringBuilder>("token");
    if (r.token) {
      NAVI_RETURN_IF_ERROR(tok.Append(*r.token));
    } else {
      tok.AppendNull();
    }
    auto& wp = w->column<shard::ListBuilder>("waypoints");
    wp.Append();
    for (const auto& c : r.candidates) {
      if (ragged) {
        auto& inner = wp.child_as<shard::ListBuilder>();
        inner.Append();
        inner.child_as<shard::NumericBuilder<double>>().AppendValues(c.data(), static_cast<int64_t>(c.size()));
      } else {
        wp.child_as<shard::FixedSizeListBuilder>().AppendValues(c.data());
      }
    }
    NAVI_RETURN_IF_ERROR(w->EndRows(1));
  }
  return w->Finish();
}

// Straight ground truth: waypoint i at (speed * 0.5 (i + 1), 0).
inline std::array<double, 24> Straight(double speed) {
  std::array<double, 24> g{};
  for (int i = 0; i < 12; ++i) g[2 * i] = speed * 0.5 * (i + 1);
  return g;
}

// One directory per test process: ctest -j runs the tests of one binary in parallel processes.
// Off the straight 2 m/s ground truth laterally by s (i + 1) at waypoint i: ADE 6.5 s, FDE 12 s.
inline std::vector<double> Ramp(double s) {
  std::vector<double> v(24);
  const auto g = Straight(2.0);
  for (int i = 0; i < 12; ++i) {
    v[2 * i] = g[2 * i];
    v[2 * i + 1] = s * (i + 1);
  }
  return v;
}

inline std::string TempDir(const std::string& name) {
  const std::string dir = std::string(NAVIDRIVE_BINARY_DIR) + "/test-tmp/" + name + "-" + std::to_string(::getpid());
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  std::filesystem::create_directories(dir, ec);
  EXPECT_FALSE(ec) << dir << ": " << ec.message();
  return dir;
}

}  // namespace navidrive::eval::testing
