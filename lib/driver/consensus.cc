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

Pairs MeanOf(const std::vector<Pairs>& samples, const std::vector<int>& members) {
  Pairs m{};
  for (int i : members) {
    for (int j = 0; j < 24; ++j) m[j] += samples[i][j];
  }
  for (double& v : m) v /= static_cast<double>(members.size());
  return m;
}

}  // namespace

std::vector<Pairs> ClusterMeans(const std::vector<Pairs>& samples, int k, int iterations) {
  const int n = static_cast<int>(samples.size());
  k = std::min(k, n);
  if (k <= 0) return {};
  std::vector<double> dist(static_cast<size_t>(n) * n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) dist[i * n + j] = MeanPairDistance(samples[i], samples[j]);
  }
  // seeds: the medoid, then repeatedly the sample farthest from every seed so far
  std::vector<int> seeds;
  {
    int medoid = 0;
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i < n; ++i) {
      const double s = std::accumulate(dist.begin() + i * n, dist.begin() + (i + 1) * n, 0.0);
      if (s < best) best = s, medoid = i;
    }
    seeds.push_back(medoid);
  }
  while (static_cast<int>(seeds.size()) < k) {
    int far = -1;
    double best = -1;
    for (int i = 0; i < n; ++i) {
      double d = std::numeric_limits<double>::infinity();
      for (int s : seeds) d = std::min(d, dist[i * n + s]);
      if (d > best) best = d, far = i;
    }
    seeds.push_back(far);
  }
  std::vector<Pairs> centers;
  for (int s : seeds) centers.push_back(samples[s]);
  std::vector<int> assign(n, -1);
  for (int it = 0; it < iterations; ++it) {
    bool changed = false;
    for (int i = 0; i < n; ++i) {
      int best_c = 0;
      double best = std::numeric_limits<double>::infinity();
      for (int c = 0; c < k; ++c) {
        const double d = MeanPairDistance(samples[i], centers[c]);
        if (d < best) best = d, best_c = c;
      }
      if (assign[i] != best_c) assign[i] = best_c, changed = true;
    }
    if (!changed) break;
    for (int c = 0; c < k; ++c) {
      std::vector<int> members;
      for (int i = 0; i < n; ++i) {
        if (assign[i] == c) members.push_back(i);
      }
      if (!members.empty()) centers[c] = MeanOf(samples, members);  // an emptied cluster keeps its center
    }
  }
  std::vector<int> size(k, 0);
  for (int a : assign) ++size[a];
  std::vector<int> order(k);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return size[a] > size[b]; });
  std::vector<Pairs> out;
  for (int c : order) out.push_back(centers[c]);
  return out;
}

std::vector<Pairs> ConsensusCandidates(const std::vector<Pairs>& samples, int k) {
  if (samples.empty() || k < 1) return {};
  std::vector<int> all(samples.size());
  std::iota(all.begin(), all.end(), 0);
  std::vector<Pairs> out = {MeanOf(samples, all)};
  for (Pairs& p : ClusterMeans(samples, k - 1)) out.push_back(p);
  return out;
}

}  // namespace navidrive::driver
