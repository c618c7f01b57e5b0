#include "eval/comfort.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace navidrive::eval {

namespace {

constexpr int kWindow = 5;

// First and second derivative at every point of a series sampled every dt, each from the
// least-squares quadratic over the 5 nearest points (shifted inward at the ends).
void SavitzkyGolay(const std::vector<double>& f, double dt, std::vector<double>* d1, std::vector<double>* d2) {
  const int n = static_cast<int>(f.size());
  d1->assign(n, 0);
  d2->assign(n, 0);
  for (int i = 0; i < n; ++i) {
    const int lo = std::clamp(i - kWindow / 2, 0, std::max(0, n - kWindow));
    const int hi = std::min(n, lo + kWindow);
    // Normal equations of c0 + c1 u + c2 u^2, u = (t_j - t_i) / dt.
    double s[5] = {0, 0, 0, 0, 0}, r[3] = {0, 0, 0};
    for (int j = lo; j < hi; ++j) {
      const double u = j - i;
      double p = 1;
      for (int k = 0; k < 5; ++k) s[k] += p, p *= u;
      r[0] += f[j], r[1] += u * f[j], r[2] += u * u * f[j];
    }
    double a[3][4] = {{s[0], s[1], s[2], r[0]}, {s[1], s[2], s[3], r[1]}, {s[2], s[3], s[4], r[2]}};
    for (int c = 0; c < 3; ++c) {  // Gaussian elimination with partial pivoting
      int piv = c;
      for (int k = c + 1; k < 3; ++k) {
        if (std::fabs(a[k][c]) > std::fabs(a[piv][c])) piv = k;
      }
      std::swap(a[c], a[piv]);
      for (int k = 0; k < 3; ++k) {
        if (k == c) continue;
        const double m = a[k][c] / a[c][c];
        for (int q = c; q < 4; ++q) a[k][q] -= m * a[c][q];
      }
    }
    (*d1)[i] = a[1][3] / a[1][1] / dt;
    (*d2)[i] = 2 * a[2][3] / a[2][2] / (dt * dt);
  }
}

}  // namespace

double ComfortTerm(const ComfortTerms& t, int term) {
  const double v[kNumComfortTerms] = {t.lon_accel_min, t.lon_accel_max, t.lat_accel, t.jerk,
                                      t.lon_jerk,      t.yaw_rate,      t.yaw_accel};
  return v[term];
}

std::array<double, kNumComfortTerms> WorstComfort(const std::vector<ComfortTerms>& terms) {
  std::array<double, kNumComfortTerms> worst;
  worst.fill(NAN);
  for (const ComfortTerms& c : terms) {
    for (int k = 0; k < kNumComfortTerms; ++k) {
      const double v = ComfortTerm(c, k);
      worst[k] = std::isnan(worst[k]) ? v : k == 0 ? std::min(worst[k], v) : std::max(worst[k], v);
    }
  }
  return worst;
}

ComfortTerms Comfort(const double* xy, int num_waypoints, const ComfortBounds& b) {
  const int n = num_waypoints + 1;  // the origin first
  std::vector<double> x(n, 0.0), y(n, 0.0);
  for (int i = 1; i < n; ++i) x[i] = xy[2 * (i - 1)], y[i] = xy[2 * (i - 1) + 1];
  std::vector<double> vx, vy, ax, ay, jx, jy, unused;
  SavitzkyGolay(x, kStepS, &vx, &ax);
  SavitzkyGolay(y, kStepS, &vy, &ay);
  std::vector<double> heading(n, 0.0), lon(n), lat(n);
  double h = 0;
  for (int i = 0; i < n; ++i) {
    if (std::hypot(vx[i], vy[i]) >= 0.2) {
      const double raw = std::atan2(vy[i], vx[i]);
      h += std::remainder(raw - h, 2 * M_PI);  // unwrapped
    }
    heading[i] = h;
    lon[i] = ax[i] * std::cos(h) + ay[i] * std::sin(h);
    lat[i] = -ax[i] * std::sin(h) + ay[i] * std::cos(h);
  }
  std::vector<double> yaw_rate, yaw_accel, lon_jerk;
  SavitzkyGolay(heading, kStepS, &yaw_rate, &yaw_accel);
  SavitzkyGolay(ax, kStepS, &jx, &unused);
  SavitzkyGolay(ay, kStepS, &jy, &unused);
  SavitzkyGolay(lon, kStepS, &lon_jerk, &unused);
  ComfortTerms t;
  t.lon_accel_min = *std::min_element(lon.begin(), lon.end());
  t.lon_accel_max = *std::max_element(lon.begin(), lon.end());
  for (int i = 0; i < n; ++i) {
    t.lat_accel = std::max(t.lat_accel, std::fabs(lat[i]));
    t.jerk = std::max(t.jerk, std::hypot(jx[i], jy[i]));
    t.lon_jerk = std::max(t.lon_jerk, std::fabs(lon_jerk[i]));
    t.yaw_rate = std::max(t.yaw_rate, std::fabs(yaw_rate[i]));
    t.yaw_accel = std::max(t.yaw_accel, std::fabs(yaw_accel[i]));
  }
  t.comfortable = t.lon_accel_min > b.lon_accel_min && t.lon_accel_max < b.lon_accel_max &&
                  t.lat_accel < b.lat_accel && t.jerk < b.jerk && t.lon_jerk < b.lon_jerk &&
                  t.yaw_rate < b.yaw_rate && t.yaw_accel < b.yaw_accel;
  return t;
}

double Progress(const double* plan, const double* truth, int num_waypoints) {
  double px = 0, py = 0, arc = 0, best_arc = 0, best_d2 = INFINITY;
  const double qx = plan[2 * (num_waypoints - 1)], qy = plan[2 * (num_waypoints - 1) + 1];
  for (int i = 0; i < num_waypoints; ++i) {
    const double x = truth[2 * i], y = truth[2 * i + 1];
    const double sx = x - px, sy = y - py, len2 = sx * sx + sy * sy;
    const double u = len2 > 0 ? std::clamp(((qx - px) * sx + (qy - py) * sy) / len2, 0.0, 1.0) : 0.0;
    const double cx = px + u * sx - qx, cy = py + u * sy - qy;
    if (cx * cx + cy * cy < best_d2) best_d2 = cx * cx + cy * cy, best_arc = arc + u * std::sqrt(len2);
    arc += std::sqrt(len2);
    px = x, py = y;
  }
  return arc < 1.0 ? 1.0 : best_arc / arc;
}

}  // namespace navidrive::eval
