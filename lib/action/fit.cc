#include "action/fit.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <Eigen/Cholesky>
#include <fmt/core.h>

namespace navidrive::action {

const char* FitStatusName(FitStatus status) {
  switch (status) {
    case FitStatus::kOk: return "ok";
    case FitStatus::kStationary: return "stationary";
    case FitStatus::kReversing: return "reversing";
    case FitStatus::kAtBound: return "at_bound";
    case FitStatus::kNotConverged: return "not_converged";
    case FitStatus::kInvalidInput: return "invalid_input";
  }
  return "unknown";
}

namespace {

Status CheckPositiveDt(double dt_s) {
  if (!(dt_s > 0) || !std::isfinite(dt_s)) return Status::InvalidArgument("dt_s must be > 0, got {}", dt_s);
  return Status::Ok();
}

}  // namespace

Status PaperFitOptions::Check() const {
  NAVI_RETURN_IF_ERROR(CheckPositiveDt(dt_s));
  if (!(lambda_jerk >= 0) || !std::isfinite(lambda_jerk)) {
    return Status::InvalidArgument("lambda_jerk must be >= 0, got {}", lambda_jerk);
  }
  if (!(lambda_curvature_rate >= 0) || !std::isfinite(lambda_curvature_rate)) {
    return Status::InvalidArgument("lambda_curvature_rate must be >= 0, got {}", lambda_curvature_rate);
  }
  return Status::Ok();
}

Status ConsistentFitOptions::Check() const {
  NAVI_RETURN_IF_ERROR(CheckPositiveDt(dt_s));
  const std::pair<double, const char*> weights[] = {{heading_weight_m_per_rad, "heading_weight_m_per_rad"},
                                                    {lambda_jerk, "lambda_jerk"},
                                                    {lambda_curvature_rate, "lambda_curvature_rate"},
                                                    {lambda_initial_accel, "lambda_initial_accel"},
                                                    {lambda_curvature, "lambda_curvature"}};
  for (const auto& [value, name] : weights) {
    if (!(value >= 0 && std::isfinite(value))) {
      return Status::InvalidArgument("{} must be a finite number >= 0, got {}", name, value);
    }
  }
  if (!(max_abs_accel_mps2 > 0)) return Status::InvalidArgument("max_abs_accel_mps2 must be > 0");
  if (!(max_abs_curvature_per_m > 0)) return Status::InvalidArgument("max_abs_curvature_per_m must be > 0");
  if (max_iterations < 1) return Status::InvalidArgument("max_iterations must be >= 1");
  if (!(step_tolerance > 0)) return Status::InvalidArgument("step_tolerance must be > 0");
  if (!(cost_tolerance >= 0)) return Status::InvalidArgument("cost_tolerance must be >= 0");
  return Status::Ok();
}

std::string ValidateFitInput(const FitInput& input) {
  if (input.wp_future.size() != 3 * kNumFuture) {
    return fmt::format("wp_future has {} values, expected {} (12 × x, y, yaw)", input.wp_future.size(),
                       3 * kNumFuture);
  }
  for (size_t i = 0; i < input.wp_future.size(); ++i) {
    if (!std::isfinite(input.wp_future[i])) {
      static const char* kNames[] = {"x", "y", "yaw"};
      return fmt::format("wp_future[{}].{} is {}", i / 3, kNames[i % 3], input.wp_future[i]);
    }
  }
  if (!std::isfinite(input.speed_mps)) return fmt::format("speed_mps is {}", input.speed_mps);
  if (!std::isfinite(input.accel_mps2)) return fmt::format("accel_mps2 is {}", input.accel_mps2);
  return "";
}

namespace {

FitResult Invalid(std::string why) {
  FitResult r;
  r.status = FitStatus::kInvalidInput;
  r.detail = std::move(why);
  return r;
}

bool AllFinite(const std::vector<Control>& controls) {
  for (const Control& c : controls) {
    if (!std::isfinite(c.accel_mps2) || !std::isfinite(c.curvature_per_m)) return false;
  }
  return true;
}

// Status of finite controls: the most telling property first.
FitStatus ClassifyControls(const State& initial, const std::vector<Control>& controls, double dt_s,
                           double max_abs_accel_mps2, double max_abs_curvature_per_m) {
  const std::vector<State> states = Integrate(initial, controls, dt_s);
  double max_speed = std::abs(initial.speed_mps);
  double min_speed = initial.speed_mps;
  for (const State& s : states) {
    max_speed = std::max(max_speed, std::abs(s.speed_mps));
    min_speed = std::min(min_speed, s.speed_mps);
  }
  if (max_speed < kStationarySpeedMps) return FitStatus::kStationary;
  if (min_speed < -kStationarySpeedMps) return FitStatus::kReversing;
  for (const Control& c : controls) {
    if (std::abs(c.accel_mps2) >= max_abs_accel_mps2 * (1 - 1e-9) ||
        std::abs(c.curvature_per_m) >= max_abs_curvature_per_m * (1 - 1e-9)) {
      return FitStatus::kAtBound;
    }
  }
  return FitStatus::kOk;
}

// ClassifyControls without bounds: stationary / reversing / ok from the speeds alone (the
// speed of the model does not depend on heading or position, so no integration of poses).
FitStatus ClassifyBySpeed(double v0, const std::vector<Control>& controls, double dt_s) {
  double v = v0, max_speed = std::abs(v0), min_speed = v0;
  for (const Control& c : controls) {
    v += c.accel_mps2 * dt_s;
    max_speed = std::max(max_speed, std::abs(v));
    min_speed = std::min(min_speed, v);
  }
  if (max_speed < kStationarySpeedMps) return FitStatus::kStationary;
  if (min_speed < -kStationarySpeedMps) return FitStatus::kReversing;
  return FitStatus::kOk;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Paper mode. Unknowns a_1..a_10 (a_0 is pinned to the measured acceleration); the speeds they
// imply, v_k = v0 + dt·Σ_{j<k} a_j for k = 1..11, are fitted to the finite-difference speeds
// |p_{k} − p_{k−1}|/dt of waypoints 1..12 (the origin is not used: the released code differences
// the future waypoints only). Then κ_0..κ_10 from the yaw column: Δθ_k = κ_k·(v_k·dt + a_k·dt²/2).
// Jerk is penalized between a_1..a_10 only (not a_0 → a_1) and curvature rate between all κ,
// exactly as released.
namespace {

// The released lsm_tikhonov's accelerations on kPoints consecutive poses at `wp`: a_0 = a0 pinned,
// the rest fitted to the finite-difference speeds.
template <int kPoints>
std::array<double, kPoints - 1> PaperAccelerations(const double* wp, double v0, double a0,
                                                  const PaperFitOptions& options) {
  constexpr int kN = kPoints - 1;  // speeds / actions
  constexpr int kU = kN - 1;       // unknown accelerations
  const double dt = options.dt_s;

  // A = lower-triangular ones · dt; column 0 multiplies the pinned a_0, the rest the unknowns.
  Eigen::Matrix<double, kN, kU> a_sub = Eigen::Matrix<double, kN, kU>::Zero();
  Eigen::Matrix<double, kN, 1> target;
  for (int k = 0; k < kN; ++k) {
    const double dx = wp[3 * (k + 1)] - wp[3 * k];
    const double dy = wp[3 * (k + 1) + 1] - wp[3 * k + 1];
    target(k) = std::hypot(dx, dy) / dt - v0 - dt * a0;
    for (int j = 1; j <= k; ++j) a_sub(k, j - 1) = dt;
  }
  // The normal matrix AᵀA + λ DᵀD depends on dt and λ only, never on the window: its solve
  // (AᵀA + λ DᵀD)⁻¹ Aᵀ is computed once per (dt, λ) and thread, and each window is one mat-vec.
  // D: first differences of the unknowns; its last row is zero in the released code.
  struct SolveCache {
    double dt = -1, lambda = -1;
    Eigen::Matrix<double, kU, kN> solve;
  };
  thread_local SolveCache cache;
  if (cache.dt != dt || cache.lambda != options.lambda_jerk) {
    Eigen::Matrix<double, kU, kU> d_jerk = Eigen::Matrix<double, kU, kU>::Zero();
    for (int i = 0; i + 1 < kU; ++i) {
      d_jerk(i, i) = -1;
      d_jerk(i, i + 1) = 1;
    }
    const Eigen::Matrix<double, kU, kU> lhs_a =
        a_sub.transpose() * a_sub + options.lambda_jerk * d_jerk.transpose() * d_jerk;
    cache.solve = lhs_a.ldlt().solve(a_sub.transpose());
    cache.dt = dt;
    cache.lambda = options.lambda_jerk;
  }
  const Eigen::Matrix<double, kU, 1> a_unknown = cache.solve * target;

  std::array<double, kN> accel{};
  accel[0] = a0;
  for (int i = 0; i < kU; ++i) accel[i + 1] = a_unknown(i);
  return accel;
}

// κ: (W² + λ DᵀD) κ = W Δθ with W = diag(distance of each step). The matrix is symmetric
// positive definite and tridiagonal, so it is solved in O(n) (Thomas algorithm, no pivoting
// needed for SPD) rather than by a dense factorization.
template <int kN>
std::array<double, kN> PaperCurvatures(const double* wp, double v0, const std::array<double, kN>& accel,
                                       const PaperFitOptions& options) {
  const double dt = options.dt_s;
  std::array<double, kN> diag{}, rhs_k{};
  const double lk = options.lambda_curvature_rate;
  double v = v0;
  for (int k = 0; k < kN; ++k) {
    const double distance_m = v * dt + 0.5 * accel[k] * dt * dt;
    // Wrapped, unlike the released code: identical unless the yaw column crosses ±π, where an
    // unwrapped difference of ~2π would become an absurd curvature.
    const double d_theta = WrapAngle(wp[3 * (k + 1) + 2] - wp[3 * k + 2]);
    // With the ego standing still every distance is 0 and only the curvature-rate penalty is
    // left, which does not fix the mean of κ (the released code would fail or return noise
    // there): a 1e-9 ridge far below any real distance² pulls κ to 0 and leaves moving clips
    // unchanged.
    diag[k] = distance_m * distance_m + 1e-9 + lk * ((k > 0) + (k + 1 < kN));
    rhs_k[k] = distance_m * d_theta;
    v += accel[k] * dt;
  }
  // Off-diagonals are all −λ.
  std::array<double, kN> c_prime{}, kappa{};
  double denom = diag[0];
  c_prime[0] = -lk / denom;
  rhs_k[0] /= denom;
  for (int k = 1; k < kN; ++k) {
    denom = diag[k] + lk * c_prime[k - 1];
    c_prime[k] = -lk / denom;
    rhs_k[k] = (rhs_k[k] + lk * rhs_k[k - 1]) / denom;
  }
  kappa[kN - 1] = rhs_k[kN - 1];
  for (int k = kN - 2; k >= 0; --k) kappa[k] = rhs_k[k] - c_prime[k] * kappa[k + 1];
  return kappa;
}

// The released lsm_tikhonov on kPoints consecutive poses (x, y, yaw) at `wp`: kPoints − 1 pairs.
template <int kPoints>
std::vector<Control> PaperTikhonov(const double* wp, double v0, double a0, const PaperFitOptions& options) {
  constexpr int kN = kPoints - 1;
  const std::array<double, kN> accel = PaperAccelerations<kPoints>(wp, v0, a0, options);
  const std::array<double, kN> kappa = PaperCurvatures<kN>(wp, v0, accel, options);
  std::vector<Control> controls(kN);
  for (int k = 0; k < kN; ++k) controls[k] = {accel[k], kappa[k]};
  return controls;
}

}  // namespace

FitResult FitPaper(const FitInput& input, const PaperFitOptions& options) {
  if (std::string why = ValidateFitInput(input); !why.empty()) return Invalid(std::move(why));
  FitResult r;
  r.controls = PaperTikhonov<kNumFuture>(input.wp_future.data(), input.speed_mps, input.accel_mps2, options);
  if (!AllFinite(r.controls)) return Invalid("the paper fit produced non-finite controls");
  r.status = ClassifyBySpeed(input.speed_mps, r.controls, options.dt_s);
  return r;
}

std::string ValidatePastFitInput(const PastFitInput& input) {
  if (input.wp_past.size() != 3 * kNumPast) {
    return fmt::format("wp_past has {} values, expected {} (4 × x, y, yaw)", input.wp_past.size(), 3 * kNumPast);
  }
  for (size_t i = 0; i < input.wp_past.size(); ++i) {
    if (!std::isfinite(input.wp_past[i])) {
      static const char* kNames[] = {"x", "y", "yaw"};
      return fmt::format("wp_past[{}].{} is {}", i / 3, kNames[i % 3], input.wp_past[i]);
    }
  }
  if (!std::isfinite(input.speed_mps)) return fmt::format("speed_mps is {}", input.speed_mps);
  if (!std::isfinite(input.accel_mps2)) return fmt::format("accel_mps2 is {}", input.accel_mps2);
  return "";
}

FitResult FitPaperPast(const PastFitInput& input, const PaperFitOptions& options) {
  if (std::string why = ValidatePastFitInput(input); !why.empty()) return Invalid(std::move(why));
  FitResult r;
  r.controls = PaperTikhonov<kNumPast>(input.wp_past.data(), input.speed_mps, input.accel_mps2, options);
  if (!AllFinite(r.controls)) return Invalid("the paper fit produced non-finite past controls");
  // As released, the segment is integrated from v0 = the current speed.
  r.status = ClassifyBySpeed(input.speed_mps, r.controls, options.dt_s);
  return r;
}

std::vector<State> IntegrateBackward(std::span<const Control> controls, double speed_mps, double dt_s) {
  std::vector<State> out;
  State s{0, 0, 0, -speed_mps};
  for (size_t j = 0; j < controls.size(); ++j) {
    s = Step(s, controls[controls.size() - 1 - j], dt_s);
    State forward = s;
    forward.speed_mps = -s.speed_mps;
    out.push_back(forward);
  }
  return out;
}

namespace {

// Consistent past fit: a small LM on the time-reversed problem (8 unknowns, fixed-size dense, as
// for the future windows). Reversed control j is chronological control kNumPast − 1 − j; reversed
// target j is wp_past[kNumPast − 1 − j]. Same residual weights, penalties, bounds and stopping
// rules as ConsistentProblem.
class PastProblem {
 public:
  static constexpr int kN = kNumPast, kM = 2 * kNumPast, kR = 3 * kNumPast;
  using Vec = Eigen::Matrix<double, kM, 1>;
  using Mat = Eigen::Matrix<double, kM, kM>;

  PastProblem(const PastFitInput& input, const ConsistentFitOptions& options)
      : options_(options), initial_{0, 0, 0, -input.speed_mps} {
    SetTargets(input.wp_past);
    SetPenalties(input.accel_mps2);
    u_.setZero();
    for (int k = 0; k < kN; ++k) u_(2 * k) = std::clamp(input.accel_mps2, -Bound(0), Bound(0));
    current_ = Cost(u_);
  }

  bool converged() const { return converged_; }
  int iterations() const { return iterations_; }
  // Chronological (oldest first).
  std::vector<Control> Controls() const {
    std::vector<Control> controls(kN);
    for (int k = 0; k < kN; ++k) controls[k] = {u_(2 * (kN - 1 - k)), u_(2 * (kN - 1 - k) + 1)};
    return controls;
  }

  // One Levenberg–Marquardt step with the bound handling of ConsistentProblem.
  void Iterate() {
    Mat h;
    Vec g;
    Linearize(&h, &g);
    Vec trial = u_ - h.ldlt().solve(g);
    for (int i = 0; i < kM; ++i) trial(i) = std::clamp(trial(i), -Bound(i), Bound(i));
    ++iterations_;
    const double change = (trial - u_).cwiseAbs().maxCoeff();
    const double trial_cost = Cost(trial);
    if (std::isfinite(trial_cost) && trial_cost <= current_) {
      const double decrease = current_ - trial_cost;
      u_ = trial;
      current_ = trial_cost;
      mu_ = std::max(mu_ / 10, 1e-12);
      if (change < options_.step_tolerance || decrease <= options_.cost_tolerance * std::max(current_, 1e-12)) {
        converged_ = true;
      }
    } else {
      mu_ *= 10;
      if (mu_ > 1e12 || change < options_.step_tolerance) converged_ = true;
    }
  }

 private:
  double Bound(int i) const { return i % 2 == 0 ? options_.max_abs_accel_mps2 : options_.max_abs_curvature_per_m; }

  static std::array<Control, kN> ToControls(const Vec& u) {
    std::array<Control, kN> c;
    for (int k = 0; k < kN; ++k) c[k] = {u(2 * k), u(2 * k + 1)};
    return c;
  }

  void SetTargets(std::span<const double> wp_past) {
    const double dt = options_.dt_s;
    double path_length_m = 0, prev_x = 0, prev_y = 0;
    for (int j = 0; j < kN; ++j) {
      const double* wp = &wp_past[3 * (kN - 1 - j)];
      path_length_m += std::hypot(wp[0] - prev_x, wp[1] - prev_y);
      prev_x = wp[0], prev_y = wp[1];
      target_.segment<3>(3 * j) << wp[0], wp[1], wp[2];
      weight_(3 * j) = weight_(3 * j + 1) = 1.0 / dt;
      weight_(3 * j + 2) = options_.heading_weight_m_per_rad *
                           std::min(1.0, path_length_m / kHeadingObservableDistanceM) / dt;
    }
  }

  void SetPenalties(double accel_mps2) {
    q_ = Mat::Zero();
    b_ = Vec::Zero();
    for (int k = 0; k + 1 < kN; ++k) {
      for (int c = 0; c < 2; ++c) {
        const double lambda = c == 0 ? options_.lambda_jerk : options_.lambda_curvature_rate;
        const int i = 2 * k + c, j = 2 * (k + 1) + c;
        q_(i, i) += lambda, q_(j, j) += lambda, q_(i, j) -= lambda, q_(j, i) -= lambda;
      }
    }
    q_(0, 0) += options_.lambda_initial_accel;
    b_(0) = options_.lambda_initial_accel * accel_mps2;
    for (int k = 0; k < kN; ++k) q_(2 * k + 1, 2 * k + 1) += options_.lambda_curvature;
    prior_constant_ = 0.5 * options_.lambda_initial_accel * accel_mps2 * accel_mps2;
  }

  double Cost(const Vec& u) const {
    const auto c = ToControls(u);
    State s = initial_;
    double sum = 0;
    for (int j = 0; j < kN; ++j) {
      s = Step(s, c[j], options_.dt_s);
      const double ex = weight_(3 * j) * (s.x_m - target_(3 * j));
      const double ey = weight_(3 * j + 1) * (s.y_m - target_(3 * j + 1));
      const double eh = weight_(3 * j + 2) * WrapAngle(s.heading_rad - target_(3 * j + 2));
      sum += ex * ex + ey * ey + eh * eh;
    }
    return 0.5 * sum + 0.5 * u.dot(q_ * u) - b_.dot(u) + prior_constant_;
  }

  void Linearize(Mat* h, Vec* g) const {
    const auto c = ToControls(u_);
    Eigen::Matrix<double, kR, 1> poses;
    Eigen::Matrix<double, kR, kM> jac;
    IntegratePoses(initial_, c, options_.dt_s, poses, jac);
    Eigen::Matrix<double, kR, 1> residual = poses - target_;
    for (int j = 0; j < kN; ++j) residual(3 * j + 2) = WrapAngle(residual(3 * j + 2));
    residual.array() *= weight_.array();
    jac = weight_.asDiagonal() * jac;
    *h = jac.transpose() * jac + q_;
    *g = jac.transpose() * residual + q_ * u_ - b_;
    for (int i = 0; i < kM; ++i) (*h)(i, i) += mu_ * std::max((*h)(i, i), 1e-12);
    for (int i = 0; i < kM; ++i) {
      if ((u_(i) >= Bound(i) && (*g)(i) < 0) || (u_(i) <= -Bound(i) && (*g)(i) > 0)) {
        h->row(i).setZero();
        h->col(i).setZero();
        (*h)(i, i) = 1;
        (*g)(i) = 0;
      }
    }
  }

  const ConsistentFitOptions& options_;
  const State initial_;
  Eigen::Matrix<double, kR, 1> target_, weight_;
  Mat q_;
  Vec b_;
  double prior_constant_ = 0;
  Vec u_;
  double current_ = 0, mu_ = 1e-3;
  bool converged_ = false;
  int iterations_ = 0;
};

// Status of finite past controls, on the forward speeds along the segment.
FitStatus ClassifyPast(const std::vector<Control>& controls, double speed_mps, const ConsistentFitOptions& options) {
  const std::vector<State> states = IntegrateBackward(controls, speed_mps, options.dt_s);
  double max_speed = std::abs(speed_mps), min_speed = speed_mps;
  for (const State& s : states) {
    max_speed = std::max(max_speed, std::abs(s.speed_mps));
    min_speed = std::min(min_speed, s.speed_mps);
  }
  if (max_speed < kStationarySpeedMps) return FitStatus::kStationary;
  if (min_speed < -kStationarySpeedMps) return FitStatus::kReversing;
  for (const Control& c : controls) {
    if (std::abs(c.accel_mps2) >= options.max_abs_accel_mps2 * (1 - 1e-9) ||
        std::abs(c.curvature_per_m) >= options.max_abs_curvature_per_m * (1 - 1e-9)) {
      return FitStatus::kAtBound;
    }
  }
  return FitStatus::kOk;
}

}  // namespace

FitResult FitConsistentPast(const PastFitInput& input, const ConsistentFitOptions& options) {
  if (std::string why = ValidatePastFitInput(input); !why.empty()) return Invalid(std::move(why));
  PastProblem problem(input, options);
  while (!problem.converged() && problem.iterations() < options.max_iterations) problem.Iterate();
  FitResult r;
  r.iterations = problem.iterations();
  r.controls = problem.Controls();
  if (!AllFinite(r.controls)) return Invalid("the consistent fit produced non-finite past controls");
  r.status = ClassifyPast(r.controls, input.speed_mps, options);
  if (!problem.converged() && r.status == FitStatus::kOk) {
    r.status = FitStatus::kNotConverged;
    r.detail = fmt::format("no convergence in {} iterations", r.iterations);
  }
  return r;
}

// ---------------------------------------------------------------------------------------------
// Consistent mode.
//
// Solver choice: one window has 24 unknowns and its Gauss–Newton matrix JᵀJ is dense (position k
// depends on every earlier control), so each window is solved with a fixed-size 24×24 Eigen LDLT
// on the stack. Stacking many windows into one sparse system for CHOLMOD gives a block-diagonal
// matrix whose blocks are exactly those dense 24×24 systems: CHOLMOD then only adds assembly,
// symbolic bookkeeping and supernode dispatch around the same dense factorizations.
// bench/action_bench.cc measures both (FitConsistentStackedCholmod is the stacked variant); on
// this 2-core machine, synthetic windows: dense ~17 k windows/s at 16, 256 and 4096 windows,
// stacked CHOLMOD 4.5 k/s at 16, 3.2 k/s at 256, 2.3 k/s at 4096 (every iteration refactors
// the whole stack until the slowest window converges).
// CHOLMOD pays off only when windows are coupled — e.g. one action sequence for a whole scene
// with states as unknowns (multiple shooting), whose normal equations are banded.

ConsistentProblem::ConsistentProblem(const FitInput& input, const ConsistentFitOptions& options)
    : options_(options), initial_{0, 0, 0, input.speed_mps}, accel_prior_mps2_(input.accel_mps2) {
  double path_length_m = 0;
  for (int k = 0; k < kNumFuture; ++k) {
    const double* wp = &input.wp_future[3 * k];
    path_length_m += k == 0 ? std::hypot(wp[0], wp[1]) : std::hypot(wp[0] - wp[-3], wp[1] - wp[-2]);
    target_.segment<3>(3 * k) << wp[0], wp[1], wp[2];
    // Errors are divided by dt, i.e. measured as the mean-velocity error of the step that should
    // have reached the point (m/s). That puts the data term in the units of the paper's speed
    // fit, so the same λ = 0.1 means the same trade-off between fidelity and smoothness.
    weight_(3 * k) = weight_(3 * k + 1) = 1.0 / options.dt_s;
    // Heading can only change by driving (Δθ = κ·distance): until the ego has covered about a
    // metre, a yaw that differs from 0 is pose noise that κ cannot — and must not — explain.
    const double observability = std::min(1.0, path_length_m / kHeadingObservableDistanceM);
    weight_(3 * k + 2) = options.heading_weight_m_per_rad * observability / options.dt_s;
  }
  // Q and b of the quadratic penalties ½uᵀQu − bᵀu: jerk on consecutive a, curvature rate on
  // consecutive κ, the a_0 prior and the κ ridge.
  q_.setZero();
  b_.setZero();
  for (int k = 0; k + 1 < kNumFuture; ++k) {
    for (int c = 0; c < 2; ++c) {
      const double lambda = c == 0 ? options.lambda_jerk : options.lambda_curvature_rate;
      const int i = 2 * k + c, j = 2 * (k + 1) + c;
      q_(i, i) += lambda;
      q_(j, j) += lambda;
      q_(i, j) -= lambda;
      q_(j, i) -= lambda;
    }
  }
  q_(0, 0) += options.lambda_initial_accel;
  b_(0) = options.lambda_initial_accel * accel_prior_mps2_;
  for (int k = 0; k < kNumFuture; ++k) q_(2 * k + 1, 2 * k + 1) += options.lambda_curvature;

  // Start from the measured acceleration and straight driving; LM takes it from there.
  u_.setZero();
  for (int k = 0; k < kNumFuture; ++k) {
    u_(2 * k) = std::clamp(accel_prior_mps2_, -options.max_abs_accel_mps2, options.max_abs_accel_mps2);
  }
  cost_ = Cost(u_);
}

double ConsistentProblem::Cost(const ControlVector& u) const {
  std::array<Control, kNumFuture> controls;
  for (int k = 0; k < kNumFuture; ++k) controls[k] = {u(2 * k), u(2 * k + 1)};
  State s = initial_;
  double position_cost = 0;
  for (int k = 0; k < kNumFuture; ++k) {
    s = Step(s, controls[k], options_.dt_s);
    const double ex = weight_(3 * k) * (s.x_m - target_(3 * k));
    const double ey = weight_(3 * k + 1) * (s.y_m - target_(3 * k + 1));
    const double eh = weight_(3 * k + 2) * WrapAngle(s.heading_rad - target_(3 * k + 2));
    position_cost += ex * ex + ey * ey + eh * eh;
  }
  // The constant term makes the a_0 prior ½λ(a_0 − a_measured)², so the cost is ≥ 0 and the
  // relative-decrease test is meaningful.
  const double prior_constant = 0.5 * options_.lambda_initial_accel * accel_prior_mps2_ * accel_prior_mps2_;
  return 0.5 * position_cost + 0.5 * u.dot(q_ * u) - b_.dot(u) + prior_constant;
}

void ConsistentProblem::Linearize(NormalMatrix* h, ControlVector* g) {
  std::array<Control, kNumFuture> controls;
  for (int k = 0; k < kNumFuture; ++k) controls[k] = {u_(2 * k), u_(2 * k + 1)};
  Eigen::Matrix<double, 3 * kNumFuture, 1> poses;
  Eigen::Matrix<double, 3 * kNumFuture, 2 * kNumFuture> jac;
  IntegratePoses(initial_, controls, options_.dt_s, poses, jac);
  Eigen::Matrix<double, 3 * kNumFuture, 1> residual = poses - target_;
  for (int k = 0; k < kNumFuture; ++k) residual(3 * k + 2) = WrapAngle(residual(3 * k + 2));
  residual.array() *= weight_.array();
  jac = weight_.asDiagonal() * jac;
  h->noalias() = jac.transpose() * jac;
  *h += q_;
  g->noalias() = jac.transpose() * residual;
  *g += q_ * u_ - b_;
  // Marquardt scaling: damping proportional to the diagonal keeps a and κ (whose scales differ by
  // ~100×) on an equal footing.
  for (int i = 0; i < 2 * kNumFuture; ++i) (*h)(i, i) += mu_ * std::max((*h)(i, i), 1e-12);
  // Freeze controls on a bound whose gradient points further out (a descent step −g would leave
  // the box); the projected step then moves the others only.
  for (int i = 0; i < 2 * kNumFuture; ++i) {
    const double bound = i % 2 == 0 ? options_.max_abs_accel_mps2 : options_.max_abs_curvature_per_m;
    const bool at_upper = u_(i) >= bound && (*g)(i) < 0;
    const bool at_lower = u_(i) <= -bound && (*g)(i) > 0;
    if (at_upper || at_lower) {
      h->row(i).setZero();
      h->col(i).setZero();
      (*h)(i, i) = 1;
      (*g)(i) = 0;
    }
  }
}

bool ConsistentProblem::TryStep(const ControlVector& step) {
  ++iterations_;
  ControlVector trial = u_ + step;
  for (int i = 0; i < 2 * kNumFuture; ++i) {
    const double bound = i % 2 == 0 ? options_.max_abs_accel_mps2 : options_.max_abs_curvature_per_m;
    trial(i) = std::clamp(trial(i), -bound, bound);
  }
  const double change = (trial - u_).cwiseAbs().maxCoeff();
  const double trial_cost = Cost(trial);
  if (std::isfinite(trial_cost) && trial_cost <= cost_) {
    // Relative decrease: at the minimum GN steps shrink quadratically, but rounding noise in the
    // cost (~1e-16 relative) keeps the last ones from reaching a fixed step threshold.
    const double decrease = cost_ - trial_cost;
    u_ = trial;
    cost_ = trial_cost;
    mu_ = std::max(mu_ / 10, 1e-12);
    if (change < options_.step_tolerance || decrease <= options_.cost_tolerance * std::max(cost_, 1e-12)) {
      converged_ = true;
    }
  } else {
    mu_ *= 10;
    // A step so damped that it cannot lower the cost any more is as converged as it gets.
    if (mu_ > 1e12 || change < options_.step_tolerance) converged_ = true;
  }
  return converged_;
}

FitResult ConsistentProblem::ToFitResult() const {
  FitResult r;
  r.controls.resize(kNumFuture);
  for (int k = 0; k < kNumFuture; ++k) r.controls[k] = {u_(2 * k), u_(2 * k + 1)};
  r.iterations = iterations_;
  if (!AllFinite(r.controls)) {
    r.controls.clear();
    r.status = FitStatus::kInvalidInput;
    r.detail = "the consistent fit produced non-finite controls";
    return r;
  }
  r.status = ClassifyControls(initial_, r.controls, options_.dt_s, options_.max_abs_accel_mps2,
                              options_.max_abs_curvature_per_m);
  if (!converged_ && r.status == FitStatus::kOk) {
    r.status = FitStatus::kNotConverged;
    r.detail = fmt::format("no convergence in {} iterations", iterations_);
  }
  return r;
}

FitResult FitConsistent(const FitInput& input, const ConsistentFitOptions& options) {
  if (std::string why = ValidateFitInput(input); !why.empty()) return Invalid(std::move(why));
  ConsistentProblem problem(input, options);
  NormalMatrix h;
  ControlVector g;
  while (!problem.converged() && problem.iterations() < options.max_iterations) {
    problem.Linearize(&h, &g);
    const ControlVector step = -h.ldlt().solve(g);
    problem.TryStep(step);
  }
  return problem.ToFitResult();
}

}  // namespace navidrive::action
