// Fits of (acceleration, curvature) controls to a clip's 12 future waypoints.
//
// Paper mode reproduces NaviDriveVLM's released formulation (utils/data_utils.py, lsm_tikhonov):
// two decoupled linear least-squares problems, one for a (speeds from finite differences of the
// waypoints, first acceleration pinned to the current one, jerk penalty) and one for κ (heading
// differences of the yaw column over the distance each step covers, curvature-rate penalty).
// It yields 11 pairs that describe waypoint 1 → 2, ..., 11 → 12, so integrating them from the
// current pose (as the paper's evaluation does) does not give the waypoints back.
//
// Consistent mode fits 12 pairs from the current state through all 12 waypoints: the error of the
// integrated positions is minimized directly (Levenberg–Marquardt on the nonlinear model) with
// Tikhonov penalties on jerk and curvature rate, a soft prior tying a_0 to the measured
// acceleration, and box bounds on a and κ.
#pragma once

#include <array>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "action/kinematics.h"
#include "clip/clips_layout.h"
#include "util/status.h"

namespace navidrive::action {

inline constexpr int kNumFuture = clip::kNumFuture;
inline constexpr int kNumPaperActions = kNumFuture - 1;

// What a fit says about one clip. Every status but kInvalidInput comes with finite controls.
enum class FitStatus {
  kOk = 0,
  kStationary,     // the ego barely moves: curvature is unobservable and was regularized to 0
  kReversing,      // the fitted speed goes negative somewhere
  kAtBound,        // a control sits on its |a| or |κ| bound
  kNotConverged,   // the iteration limit was reached
  kInvalidInput,   // NaN/inf or a wrong number of values: no controls
};
const char* FitStatusName(FitStatus status);

// The inputs of one fit: the current ego state and the future waypoints in the current ego
// frame (x forward, y left), waypoint i at t = dt·(i + 1).
struct FitInput {
  std::span<const double> wp_future;  // kNumFuture × (x, y, yaw)
  double speed_mps = 0;
  double accel_mps2 = 0;  // longitudinal
};

struct FitResult {
  FitStatus status = FitStatus::kOk;
  std::string detail;  // why, for kInvalidInput and kNotConverged
  std::vector<Control> controls;
  int iterations = 0;
};

struct PaperFitOptions {
  double dt_s = kDtS;
  double lambda_jerk = 0.1;
  double lambda_curvature_rate = 0.1;
  Status Check() const;
};

struct ConsistentFitOptions {
  double dt_s = kDtS;
  // Weight of the heading error against the waypoints' yaw column, in m/rad (1: 0.01 rad counts
  // like 1 cm). Positions alone leave a zig-zag of κ almost unobservable — alternating headings
  // cancel in the trapezoidal position update — and the fit would use it to absorb speed noise.
  double heading_weight_m_per_rad = 1.0;
  // Weights of squared differences of consecutive controls, relative to the squared pose errors
  // divided by dt² — (m/s)², the units of the paper's speed residual — so λ_jerk is in
  // (m/s)²/(m/s²)² as in paper mode and the defaults coincide.
  double lambda_jerk = 0.1;
  double lambda_curvature_rate = 0.1;
  // Soft prior a_0 ≈ measured acceleration: soft because CAN-bus acceleration is noisy and a
  // hard pin is what makes the paper's first action disagree with the waypoints.
  double lambda_initial_accel = 0.1;
  // A small ridge on κ so the normal equations stay positive definite when v ≈ 0 (κ then has no
  // effect on positions) and κ settles at 0 instead of drifting.
  double lambda_curvature = 1e-3;
  double max_abs_accel_mps2 = 9.8;
  double max_abs_curvature_per_m = 0.2;
  int max_iterations = 50;
  // Stop when no control changes by more than this in one step.
  double step_tolerance = 1e-9;
  // ... or when an accepted step lowers the cost by less than this fraction.
  double cost_tolerance = 1e-10;
  Status Check() const;
};

// The heading error of a waypoint counts fully once the path to it is this long (less before).
inline constexpr double kHeadingObservableDistanceM = 1.0;

// Below this speed everywhere along the window the ego counts as stationary.
inline constexpr double kStationarySpeedMps = 0.2;

// Checks the inputs for NaN/inf and counts; an empty string when they are fine.
std::string ValidateFitInput(const FitInput& input);

FitResult FitPaper(const FitInput& input, const PaperFitOptions& options);
FitResult FitConsistent(const FitInput& input, const ConsistentFitOptions& options);

// ---- past actions: the controls that brought the ego to its current pose ----
//
// The clips shard's wp_past holds kNumPast × (x, y, yaw), oldest first (t = −2 s … −0.5 s), in the
// current ego frame; the current pose is the origin with heading 0.
inline constexpr int kNumPast = clip::kNumPast;

struct PastFitInput {
  std::span<const double> wp_past;  // kNumPast × (x, y, yaw), oldest first
  double speed_mps = 0;             // at t = 0
  double accel_mps2 = 0;            // at t = 0, longitudinal
};
std::string ValidatePastFitInput(const PastFitInput& input);

// Paper mode's past actions, exactly the released records' `action_past`: the paper's fit run on
// the 4 past waypoints alone (3 finite-difference speeds → 3 pairs describing wp_past[0] → [1],
// [1] → [2], [2] → [3]), with the *current* speed and acceleration as its v0 and pinned a_0 — as
// released, although those belong to t = 0, not to t = −2 s where the segment starts, and the
// step from wp_past[3] to the current pose is not covered. Verified against all 195 + 49 released
// mini records (tests/action/past_fit_test.cc).
FitResult FitPaperPast(const PastFitInput& input, const PaperFitOptions& options);

// Consistent mode's past actions: kNumPast pairs, chronological, controls[k] driving wp_past[k] →
// wp_past[k+1] and controls[3] wp_past[3] → the current pose, such that the ego arrives at the
// origin with exactly the current speed. Fitted backward in time: a step of the model is
// time-reversible (integrating from (x', y', θ', −v') with the same (a, κ) lands on (x, y, θ, −v)),
// so it is the consistent fit from the current state with speed −v0 through the past waypoints
// newest first, the a prior tying the last past control to the current acceleration.
FitResult FitConsistentPast(const PastFitInput& input, const ConsistentFitOptions& options);

// The past poses the controls reach when integrated backward from the current state (origin,
// heading 0, speed speed_mps): result[j] is the pose after undoing controls[n-1], ..., controls[n-1-j],
// i.e. the estimate of the pose before controls[n-1-j]; speeds are forward (positive) speeds.
std::vector<State> IntegrateBackward(std::span<const Control> controls, double speed_mps, double dt_s = kDtS);

// ---- the consistent fit as an LM problem, shared by the dense and the stacked sparse solvers ----

using ControlVector = Eigen::Matrix<double, 2 * kNumFuture, 1>;
using NormalMatrix = Eigen::Matrix<double, 2 * kNumFuture, 2 * kNumFuture>;

class ConsistentProblem {
 public:
  // `input` must have passed ValidateFitInput.
  ConsistentProblem(const FitInput& input, const ConsistentFitOptions& options);

  const ControlVector& controls() const { return u_; }
  double cost() const { return cost_; }
  double lm_damping() const { return mu_; }

  // Gauss–Newton normal equations at the current controls (H = JᵀJ + Q, g = gradient), with the
  // LM damping on the diagonal and the controls held on a bound (gradient pushing outward)
  // frozen: their rows and columns are identity so the step leaves them alone.
  void Linearize(NormalMatrix* h, ControlVector* g);
  // Tries u + step (clamped to the bounds); keeps it and lowers the damping if the cost drops,
  // else raises the damping. Returns true when the iteration has converged.
  bool TryStep(const ControlVector& step);
  bool converged() const { return converged_; }
  int iterations() const { return iterations_; }
  FitResult ToFitResult() const;

 private:
  double Cost(const ControlVector& u) const;

  ConsistentFitOptions options_;
  State initial_;
  double accel_prior_mps2_;
  Eigen::Matrix<double, 3 * kNumFuture, 1> target_;  // (x_1, y_1, θ_1, ..., θ_12)
  Eigen::Matrix<double, 3 * kNumFuture, 1> weight_;
  NormalMatrix q_;                                   // the quadratic penalties
  ControlVector b_;                                  // their linear part
  ControlVector u_;
  double cost_ = 0;
  double mu_ = 1e-3;
  int iterations_ = 0;
  bool converged_ = false;
};

// Consistent fits of many windows, with each LM iteration's normal equations stacked into one
// block-diagonal sparse system solved by CHOLMOD. Same answers as FitConsistent per window; it
// exists to measure which solver to use (see bench/action_bench.cc and the note in fit.cc).
std::vector<FitResult> FitConsistentStackedCholmod(std::span<const FitInput> inputs,
                                                   const ConsistentFitOptions& options);

}  // namespace navidrive::action
