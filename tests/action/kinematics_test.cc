#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "action/kinematics.h"

namespace navidrive::action {
namespace {

// Straight line, constant acceleration: the trapezoid on v is exact, x = v0·t + a·t²/2.
TEST(Kinematics, StraightConstantAccelerationMatchesClosedForm) {
  const std::vector<Control> controls(12, Control{1.5, 0.0});
  const auto states = Integrate({0, 0, 0, 4.0}, controls, kDtS);
  ASSERT_EQ(states.size(), 12u);
  for (int k = 0; k < 12; ++k) {
    const double t = kDtS * (k + 1);
    EXPECT_NEAR(states[k].x_m, 4.0 * t + 0.5 * 1.5 * t * t, 1e-12) << k;
    EXPECT_NEAR(states[k].y_m, 0.0, 1e-12);
    EXPECT_NEAR(states[k].speed_mps, 4.0 + 1.5 * t, 1e-12);
  }
  // IntegrateXy writes the same positions as pairs
  double xy[24];
  IntegrateXy({0, 0, 0, 4.0}, controls, kDtS, xy);
  for (int k = 0; k < 12; ++k) {
    const double t = kDtS * (k + 1);
    EXPECT_NEAR(xy[2 * k], 4.0 * t + 0.5 * 1.5 * t * t, 1e-12) << k;
    EXPECT_NEAR(xy[2 * k + 1], 0.0, 1e-12) << k;
  }
}

// Constant speed and curvature: heading grows by v·κ·dt per step exactly. Each trapezoid step is
// d·cos(Δθ/2) long along the mean heading, a chord of the circle of radius ρ = d / (2 tan(Δθ/2)):
// with d = 2.5 m and Δθ = 0.125 rad, ρ = 19.974 m instead of 1/κ = 20 m, so the positions sit on
// that circle (to rounding) and stray from the true one by 2.6 cm at most, at 6 s.
TEST(Kinematics, ConstantCurvatureTracksCircle) {
  const double v = 5.0, kappa = 0.05;  // radius 20 m, 30 m of arc in 6 s
  const std::vector<Control> controls(12, Control{0.0, kappa});
  const auto states = Integrate({0, 0, 0, v}, controls, kDtS);
  const double d = v * kDtS, dtheta = kappa * d;
  const double rho = d / (2 * std::tan(dtheta / 2));
  double worst = 0;
  for (int k = 0; k < 12; ++k) {
    const double theta = dtheta * (k + 1);
    EXPECT_NEAR(states[k].heading_rad, theta, 1e-12);
    EXPECT_NEAR(states[k].x_m, rho * std::sin(theta), 1e-9) << k;
    EXPECT_NEAR(states[k].y_m, rho * (1 - std::cos(theta)), 1e-9) << k;
    worst = std::max({worst, std::abs(states[k].x_m - std::sin(theta) / kappa),
                      std::abs(states[k].y_m - (1 - std::cos(theta)) / kappa)});
  }
  EXPECT_NEAR(worst, 0.02598, 1e-5);
}

TEST(Kinematics, StepMatchesHandComputedValues) {
  // v' = 3 + 2·0.5 = 4; distance = 1.5 + 0.25 = 1.75; θ' = 0.1 + 0.2·1.75 = 0.45.
  const State n = Step({1.0, 2.0, 0.1, 3.0}, {2.0, 0.2}, 0.5);
  EXPECT_DOUBLE_EQ(n.speed_mps, 4.0);
  EXPECT_NEAR(n.heading_rad, 0.45, 1e-15);
  EXPECT_NEAR(n.x_m, 1.0 + 0.25 * (3 * std::cos(0.1) + 4 * std::cos(0.45)), 1e-14);
  EXPECT_NEAR(n.y_m, 2.0 + 0.25 * (3 * std::sin(0.1) + 4 * std::sin(0.45)), 1e-14);
}

TEST(Kinematics, StepJacobianMatchesCentralDifferences) {
  const State s{1.0, -2.0, 0.3, 6.0};
  const Control u{-1.2, 0.04};
  StepJacobian jac;
  Step(s, u, kDtS, &jac);
  auto as_vec = [](const State& x) { return Eigen::Vector4d(x.x_m, x.y_m, x.heading_rad, x.speed_mps); };
  const double h = 1e-6;
  for (int i = 0; i < 4; ++i) {
    Eigen::Vector4d plus = as_vec(s), minus = as_vec(s);
    plus(i) += h;
    minus(i) -= h;
    const Eigen::Vector4d fd = (as_vec(Step({plus(0), plus(1), plus(2), plus(3)}, u, kDtS)) -
                                as_vec(Step({minus(0), minus(1), minus(2), minus(3)}, u, kDtS))) / (2 * h);
    for (int r = 0; r < 4; ++r) EXPECT_NEAR(jac.d_state(r, i), fd(r), 1e-7) << "d state " << r << " / d state " << i;
  }
  for (int i = 0; i < 2; ++i) {
    Control plus = u, minus = u;
    (i == 0 ? plus.accel_mps2 : plus.curvature_per_m) += h;
    (i == 0 ? minus.accel_mps2 : minus.curvature_per_m) -= h;
    const Eigen::Vector4d fd = (as_vec(Step(s, plus, kDtS)) - as_vec(Step(s, minus, kDtS))) / (2 * h);
    for (int r = 0; r < 4; ++r) EXPECT_NEAR(jac.d_control(r, i), fd(r), 1e-7) << "d state " << r << " / d control " << i;
  }
}

TEST(Kinematics, PositionJacobianOverHorizonMatchesCentralDifferences) {
  std::vector<Control> controls;
  for (int k = 0; k < 12; ++k) controls.push_back({0.8 * std::sin(0.7 * k), 0.03 * std::cos(0.4 * k)});
  const State initial{0, 0, 0, 7.0};
  Eigen::VectorXd positions(24);
  Eigen::MatrixXd jac(24, 24);
  IntegratePositions(initial, controls, kDtS, positions, jac);

  auto positions_of = [&](const std::vector<Control>& c) {
    Eigen::VectorXd p(24);
    const auto states = Integrate(initial, c, kDtS);
    for (int k = 0; k < 12; ++k) p.segment<2>(2 * k) << states[k].x_m, states[k].y_m;
    return p;
  };
  EXPECT_LT((positions - positions_of(controls)).cwiseAbs().maxCoeff(), 1e-12);
  const double h = 1e-6;
  for (int j = 0; j < 24; ++j) {
    auto plus = controls, minus = controls;
    (j % 2 == 0 ? plus[j / 2].accel_mps2 : plus[j / 2].curvature_per_m) += h;
    (j % 2 == 0 ? minus[j / 2].accel_mps2 : minus[j / 2].curvature_per_m) -= h;
    const Eigen::VectorXd fd = (positions_of(plus) - positions_of(minus)) / (2 * h);
    for (int r = 0; r < 24; ++r) {
      EXPECT_NEAR(jac(r, j), fd(r), 1e-6 * std::max(1.0, std::abs(fd(r)))) << "row " << r << " col " << j;
    }
  }
  // Causality: a position never depends on later controls.
  for (int r = 0; r < 24; ++r) {
    for (int j = 2 * (r / 2 + 1); j < 24; ++j) EXPECT_EQ(jac(r, j), 0.0);
  }
}

TEST(Kinematics, WrapAngleMapsIntoHalfOpenInterval) {
  EXPECT_NEAR(WrapAngle(3 * std::numbers::pi / 2), -std::numbers::pi / 2, 1e-12);
  EXPECT_NEAR(WrapAngle(-3 * std::numbers::pi / 2), std::numbers::pi / 2, 1e-12);
  EXPECT_NEAR(WrapAngle(-std::numbers::pi), std::numbers::pi, 1e-12);
  EXPECT_NEAR(WrapAngle(0.25), 0.25, 1e-15);
}

}  // namespace
}  // namespace navidrive::action
