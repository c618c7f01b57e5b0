#include "action/kinematics.h"

#include <cmath>
#include <numbers>

namespace navidrive::action {

double WrapAngle(double angle_rad) {
  double wrapped = std::remainder(angle_rad, 2 * std::numbers::pi);
  if (wrapped <= -std::numbers::pi) wrapped += 2 * std::numbers::pi;
  return wrapped;
}

State Step(const State& s, const Control& u, double dt_s) {
  const double v1 = s.speed_mps + u.accel_mps2 * dt_s;
  const double distance_m = s.speed_mps * dt_s + 0.5 * u.accel_mps2 * dt_s * dt_s;
  const double th1 = s.heading_rad + u.curvature_per_m * distance_m;
  State n;
  n.speed_mps = v1;
  n.heading_rad = th1;
  n.x_m = s.x_m + 0.5 * dt_s * (s.speed_mps * std::cos(s.heading_rad) + v1 * std::cos(th1));
  n.y_m = s.y_m + 0.5 * dt_s * (s.speed_mps * std::sin(s.heading_rad) + v1 * std::sin(th1));
  return n;
}

State Step(const State& s, const Control& u, double dt_s, StepJacobian* jac) {
  const double dt = dt_s;
  const double v0 = s.speed_mps;
  const double a = u.accel_mps2;
  const double k = u.curvature_per_m;
  const double v1 = v0 + a * dt;
  const double distance_m = v0 * dt + 0.5 * a * dt * dt;
  const double th0 = s.heading_rad;
  const double th1 = th0 + k * distance_m;
  const double c0 = std::cos(th0), s0 = std::sin(th0), c1 = std::cos(th1), s1 = std::sin(th1);
  const double h = 0.5 * dt;

  State n;
  n.speed_mps = v1;
  n.heading_rad = th1;
  n.x_m = s.x_m + h * (v0 * c0 + v1 * c1);
  n.y_m = s.y_m + h * (v0 * s0 + v1 * s1);

  // Partials of the intermediate quantities.
  const double dth1_dv = k * dt, dth1_da = 0.5 * k * dt * dt, dth1_dk = distance_m;
  const double dv1_da = dt;

  Eigen::Matrix4d& F = jac->d_state;
  F.setZero();
  F(0, 0) = 1;
  F(0, 2) = h * (-v0 * s0 - v1 * s1);
  F(0, 3) = h * (c0 + c1 - v1 * s1 * dth1_dv);
  F(1, 1) = 1;
  F(1, 2) = h * (v0 * c0 + v1 * c1);
  F(1, 3) = h * (s0 + s1 + v1 * c1 * dth1_dv);
  F(2, 2) = 1;
  F(2, 3) = dth1_dv;
  F(3, 3) = 1;

  Eigen::Matrix<double, 4, 2>& G = jac->d_control;
  G(0, 0) = h * (dv1_da * c1 - v1 * s1 * dth1_da);
  G(0, 1) = h * (-v1 * s1 * dth1_dk);
  G(1, 0) = h * (dv1_da * s1 + v1 * c1 * dth1_da);
  G(1, 1) = h * (v1 * c1 * dth1_dk);
  G(2, 0) = dth1_da;
  G(2, 1) = dth1_dk;
  G(3, 0) = dv1_da;
  G(3, 1) = 0;
  return n;
}

std::vector<State> Integrate(const State& initial, std::span<const Control> controls, double dt_s) {
  std::vector<State> states;
  states.reserve(controls.size());
  State s = initial;
  for (const Control& u : controls) {
    s = Step(s, u, dt_s);
    states.push_back(s);
  }
  return states;
}

void IntegrateXy(const State& initial, std::span<const Control> controls, double dt_s, double* xy) {
  State s = initial;
  for (size_t k = 0; k < controls.size(); ++k) {
    s = Step(s, controls[k], dt_s);
    xy[2 * k] = s.x_m, xy[2 * k + 1] = s.y_m;
  }
}

namespace {

// Forward-mode sensitivities: column block j of `sens` is d(state_k)/d(control_j). Only columns
// j < k are non-zero, so each step touches 2k columns: O(n²) for the whole horizon. Writes the
// first `rows_per_step` state components (x, y[, θ]) of every step.
void IntegrateWithSensitivities(const State& initial, std::span<const Control> controls, double dt_s,
                                int rows_per_step, Eigen::Ref<Eigen::VectorXd> values,
                                Eigen::Ref<Eigen::MatrixXd> jacobian, std::vector<State>* states) {
  const int n = static_cast<int>(controls.size());
  Eigen::Matrix<double, 4, Eigen::Dynamic> sens = Eigen::Matrix<double, 4, Eigen::Dynamic>::Zero(4, 2 * n);
  jacobian.setZero();
  if (states != nullptr) states->clear();
  State s = initial;
  StepJacobian jac;
  for (int k = 0; k < n; ++k) {
    s = Step(s, controls[k], dt_s, &jac);
    if (k > 0) sens.leftCols(2 * k) = jac.d_state * sens.leftCols(2 * k);
    sens.middleCols<2>(2 * k) = jac.d_control;
    const int r = rows_per_step * k;
    values(r) = s.x_m;
    values(r + 1) = s.y_m;
    if (rows_per_step == 3) values(r + 2) = s.heading_rad;
    jacobian.block(r, 0, rows_per_step, 2 * (k + 1)) = sens.topLeftCorner(rows_per_step, 2 * (k + 1));
    if (states != nullptr) states->push_back(s);
  }
}

}  // namespace

void IntegratePositions(const State& initial, std::span<const Control> controls, double dt_s,
                        Eigen::Ref<Eigen::VectorXd> positions, Eigen::Ref<Eigen::MatrixXd> d_positions,
                        std::vector<State>* states) {
  IntegrateWithSensitivities(initial, controls, dt_s, 2, positions, d_positions, states);
}

void IntegratePoses(const State& initial, std::span<const Control> controls, double dt_s,
                    Eigen::Ref<Eigen::VectorXd> poses, Eigen::Ref<Eigen::MatrixXd> d_poses) {
  IntegrateWithSensitivities(initial, controls, dt_s, 3, poses, d_poses, nullptr);
}

}  // namespace navidrive::action
