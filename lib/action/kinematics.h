// The unicycle model with (acceleration, curvature) controls that NaviDriveVLM borrows from
// Alpamayo-R1, and its Jacobians. One step of dt_s:
//   v' = v + a·dt
//   θ' = θ + κ·(v·dt + a·dt²/2)          (κ times the distance the exact v(t) covers)
//   x' = x + dt/2·(v·cos θ + v'·cos θ')   (trapezoidal rule on the velocity vector)
//   y' = y + dt/2·(v·sin θ + v'·sin θ')
// Every fit and every round trip in navidrive uses this one implementation, so actions written by
// action-fit reproduce their waypoints exactly when integrated by the Driver or eval.
#pragma once

#include <span>
#include <vector>

#include <Eigen/Core>

namespace navidrive::action {

// The paper's and nuScenes' keyframe spacing: waypoint i is at t = kDtS·(i + 1).
inline constexpr double kDtS = 0.5;

struct State {
  double x_m = 0;
  double y_m = 0;
  double heading_rad = 0;
  double speed_mps = 0;
};

struct Control {
  double accel_mps2 = 0;
  double curvature_per_m = 0;
};

// d(next state)/d(state) and d(next state)/d(control); rows and columns in the order
// (x, y, heading, speed) and (accel, curvature).
struct StepJacobian {
  Eigen::Matrix4d d_state;
  Eigen::Matrix<double, 4, 2> d_control;
};

State Step(const State& state, const Control& control, double dt_s);
State Step(const State& state, const Control& control, double dt_s, StepJacobian* jacobian);

// States after each control: result[k] is the state after controls[0..k].
std::vector<State> Integrate(const State& initial, std::span<const Control> controls, double dt_s);

// The positions of Integrate alone, as pairs: xy[2k], xy[2k + 1] = x, y after controls[0..k];
// xy holds 2 * controls.size() values.
void IntegrateXy(const State& initial, std::span<const Control> controls, double dt_s, double* xy);

// Positions after each control and their Jacobian with respect to the controls:
// positions is (2n) = (x_1, y_1, ..., x_n, y_n); d_positions is (2n × 2n) with columns
// (a_0, κ_0, ..., a_{n-1}, κ_{n-1}). It is block lower-triangular (position k depends on
// controls 0..k-1 only), which the fits exploit. Both outputs must be pre-sized; fixed-size Eigen
// matrices bind to these Refs, so the 12-step fit pays no allocation.
void IntegratePositions(const State& initial, std::span<const Control> controls, double dt_s,
                        Eigen::Ref<Eigen::VectorXd> positions, Eigen::Ref<Eigen::MatrixXd> d_positions,
                        std::vector<State>* states = nullptr);

// Like IntegratePositions with headings too: poses is (3n) = (x_1, y_1, θ_1, ..., θ_n) and
// d_poses (3n × 2n).
void IntegratePoses(const State& initial, std::span<const Control> controls, double dt_s,
                    Eigen::Ref<Eigen::VectorXd> poses, Eigen::Ref<Eigen::MatrixXd> d_poses);

// Wraps an angle difference to (-π, π].
double WrapAngle(double angle_rad);

}  // namespace navidrive::action
