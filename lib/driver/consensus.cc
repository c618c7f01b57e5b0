#include "driver/consensus.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace navidrive::driver {

double MeanPairDistance(const Pairs& a, const Pairs& b) {
  double s = 0;
  for (int i = 0; i < 12; ++i) s += std::hypot(a[2 * i] - b[2 * i], a[2 * i + 1] - b[2 * i + 1]);
  return s / 12;
}

namespace {

Pairs MedianOf(const std::vector<Pairs>& samples) {
  Pairs m{};
  const size_t n = samples.size(), mid = n / 2;
  std::vector<double> v(n);
  for (int j = 0; j < 24; ++j) {
    for (size_t i = 0; i < n; ++i) v[i] = samples[i][j];
    std::nth_element(v.begin(), v.begin() + mid, v.end());
    m[j] = v[mid];
    if (n % 2 == 0) m[j] = 0.5 * (m[j] + *std::max_element(v.begin(), v.begin() + mid));
  }
  return m;
}

}  // namespace

std::vector<Pairs> ConsensusCandidates(const std::vector<Pairs>& samples, int k, int iterations) {
  const int n = static_cast<int>(samples.size());
  if (n == 0 || k < 1) return {};
  std::vector<Pairs> centers = {MedianOf(samples)};  // center 0: held at the median
  const int total = 1 + std::min(k - 1, n);
  // seeds: repeatedly the sample farthest from every center so far
  std::vector<double> nearest(n);
  for (int i = 0; i < n; ++i) nearest[i] = MeanPairDistance(samples[i], centers[0]);
  while (static_cast<int>(centers.size()) < total) {
    const int far = static_cast<int>(std::max_element(nearest.begin(), nearest.end()) - nearest.begin());
    centers.push_back(samples[far]);
    for (int i = 0; i < n; ++i) nearest[i] = std::min(nearest[i], MeanPairDistance(samples[i], centers.back()));
  }
  std::vector<int> assign(n, -1);
  for (int it = 0; it < iterations; ++it) {
    bool changed = false;
    for (int i = 0; i < n; ++i) {
      int best_c = 0;
      double best = std::numeric_limits<double>::infinity();
      for (int c = 0; c < total; ++c) {
        const double d = MeanPairDistance(samples[i], centers[c]);
        if (d < best) best = d, best_c = c;
      }
      if (assign[i] != best_c) assign[i] = best_c, changed = true;
    }
    if (!changed) break;
    // the free centers move to their members' mean (an emptied one stays); center 0 is held
    std::vector<Pairs> sum(total, Pairs{});
    std::vector<int> count(total, 0);
    for (int i = 0; i < n; ++i) {
      ++count[assign[i]];
      for (int j = 0; j < 24; ++j) sum[assign[i]][j] += samples[i][j];
    }
    for (int c = 1; c < total; ++c) {
      if (count[c] == 0) continue;
      for (int j = 0; j < 24; ++j) centers[c][j] = sum[c][j] / count[c];
    }
  }
  std::vector<int> size(total, 0);
  for (int a : assign) ++size[a];
  std::vector<int> order(total - 1);
  std::iota(order.begin(), order.end(), 1);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return size[a] > size[b]; });
  std::vector<Pairs> out = {centers[0]};
  for (int c : order) out.push_back(centers[c]);
  return out;
}

}  // namespace navidrive::driver
