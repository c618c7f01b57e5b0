#include "eval/bootstrap.h"

#include <algorithm>
#include <cmath>

namespace navidrive::eval {

namespace {

// Percentile by linear interpolation between order statistics (numpy's default).
double Quantile(std::vector<double>& v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(pos));
  const size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (pos - static_cast<double>(i)) * (v[j] - v[i]);
}

}  // namespace

std::vector<Interval> BootstrapMeanCI(const double* values, int64_t n, int m, int resamples, uint64_t seed,
                                      double level) {
  std::vector<Interval> out(m);
  if (n == 0 || resamples <= 0) return out;
  std::vector<std::vector<double>> means(m, std::vector<double>(resamples));
  std::vector<double> acc(m);
  Rng rng = BootstrapRng(seed);
  for (int b = 0; b < resamples; ++b) {
    std::fill(acc.begin(), acc.end(), 0.0);
    for (int64_t i = 0; i < n; ++i) {
      const double* row = values + static_cast<int64_t>(rng.Below(n)) * m;
      for (int j = 0; j < m; ++j) acc[j] += row[j];
    }
    for (int j = 0; j < m; ++j) means[j][b] = acc[j] / static_cast<double>(n);
  }
  const double alpha = (1.0 - level) / 2.0;
  for (int j = 0; j < m; ++j) out[j] = {Quantile(means[j], alpha), Quantile(means[j], 1.0 - alpha)};
  return out;
}

PairedComparison PairedBootstrap(const std::vector<double>& a, const std::vector<double>& b, int resamples,
                                 uint64_t seed, double level) {
  PairedComparison r;
  const int64_t n = static_cast<int64_t>(std::min(a.size(), b.size()));
  r.n = n;
  if (n == 0) return r;
  std::vector<double> d(n);
  for (int64_t i = 0; i < n; ++i) {
    d[i] = a[i] - b[i];
    r.mean_a += a[i];
    r.mean_b += b[i];
    r.mean_diff += d[i];
  }
  r.mean_a /= static_cast<double>(n);
  r.mean_b /= static_cast<double>(n);
  r.mean_diff /= static_cast<double>(n);
  if (resamples <= 0) return r;
  std::vector<double> means(resamples);
  Rng rng = BootstrapRng(seed);
  int64_t extreme = 0;
  for (int k = 0; k < resamples; ++k) {
    double acc = 0;
    for (int64_t i = 0; i < n; ++i) acc += d[rng.Below(n)];
    means[k] = acc / static_cast<double>(n);
    // Under H0 the resampled mean, centred on the observed one, is as far from 0 as observed. The
    // 1e-12 m tolerance makes float noise between equal trajectories count as no difference (p = 1).
    if (std::fabs(means[k] - r.mean_diff) >= std::fabs(r.mean_diff) - 1e-12) ++extreme;
  }
  r.p_value = static_cast<double>(extreme + 1) / static_cast<double>(resamples + 1);
  const double alpha = (1.0 - level) / 2.0;
  r.ci = {Quantile(means, alpha), Quantile(means, 1.0 - alpha)};
  return r;
}

}  // namespace navidrive::eval
