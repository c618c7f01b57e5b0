#include "driver/sample/consensus.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "eval/metrics.h"

namespace navidrive::driver {

double MeanPairDistance(const Pairs& a, const Pairs& b) {
  double s = 0;
  for (int i = 0; i < clip::kNumFuture; ++i) s += std::hypot(a[2 * i] - b[2 * i], a[2 * i + 1] - b[2 * i + 1]);
  return s / clip::kNumFuture;
}

namespace {

// The median of v (for an even count the mean of the two middle values); reorders v.
double MedianOfValues(std::vector<double>& v) {
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  const double m = v[mid];
  return v.size() % 2 ? m : 0.5 * (m + *std::max_element(v.begin(), v.begin() + mid));
}

// The index of the center nearest to `sample` by MeanPairDistance (ties: the lower index).
int NearestCenter(const Pairs& sample, const std::vector<Pairs>& centers) {
  int best_c = 0;
  double best = std::numeric_limits<double>::infinity();
  for (int c = 0; c < static_cast<int>(centers.size()); ++c) {
    const double d = MeanPairDistance(sample, centers[c]);
    if (d < best) best = d, best_c = c;
  }
  return best_c;
}

Pairs MedianOf(const std::vector<Pairs>& samples) {
  Pairs m{};
  std::vector<double> v(samples.size());
  for (int j = 0; j < kTargetValues; ++j) {
    for (size_t i = 0; i < samples.size(); ++i) v[i] = samples[i][j];
    m[j] = MedianOfValues(v);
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
      const int best_c = NearestCenter(samples[i], centers);
      if (assign[i] != best_c) assign[i] = best_c, changed = true;
    }
    if (!changed) break;
    // the free centers move to their members' mean (an emptied one stays); center 0 is held
    std::vector<Pairs> sum(total, Pairs{});
    std::vector<int> count(total, 0);
    for (int i = 0; i < n; ++i) {
      ++count[assign[i]];
      for (int j = 0; j < kTargetValues; ++j) sum[assign[i]][j] += samples[i][j];
    }
    for (int c = 1; c < total; ++c) {
      if (count[c] == 0) continue;
      for (int j = 0; j < kTargetValues; ++j) centers[c][j] = sum[c][j] / count[c];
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

double AtTimeError(const Pairs& truth, const Pairs& candidate) {
  double s = 0;
  for (int h = 0; h < 3; ++h) {  // eval-l2's 1, 2, 3 s
    const int i = eval::kHorizonIndex[h];
    s += std::hypot(truth[2 * i] - candidate[2 * i], truth[2 * i + 1] - candidate[2 * i + 1]);
  }
  return s / 3;
}

namespace {

// Risk selection's pool (the median, the cluster means, then the samples) and, for sample i and
// pool entry j, near[i * p + j]: how close i finds j (infinite when j is sample i itself, or a
// cluster mean equal to it); charge[i * p + j]: what it costs when j is the one it picks.
struct RiskPool {
  std::vector<Pairs> entries;
  int n = 0, p = 0;
  std::vector<double> near, charge;

  // The mean charge of the samples when each picks its nearest member of `set`.
  double Cost(const std::vector<int>& set) const {
    double s = 0;
    for (int i = 0; i < n; ++i) {
      int pick = set[0];
      double best = near[i * p + pick];
      for (size_t m = 1; m < set.size(); ++m) {
        if (near[i * p + set[m]] < best) best = near[i * p + set[m]], pick = set[m];
      }
      s += charge[i * p + pick];
    }
    return s / n;
  }
};

RiskPool MakeRiskPool(const std::vector<Pairs>& samples, int k, const std::function<Pairs(const Pairs&)>& to_xy) {
  RiskPool pool;
  pool.entries = ConsensusCandidates(samples, k);
  const int clusters = static_cast<int>(pool.entries.size());  // the median, then the cluster means
  pool.entries.insert(pool.entries.end(), samples.begin(), samples.end());
  const int n = pool.n = static_cast<int>(samples.size()), p = pool.p = static_cast<int>(pool.entries.size());
  auto xy = [&](const Pairs& a) { return to_xy ? to_xy(a) : a; };
  std::vector<Pairs> sample_xy(n), pool_xy(p);
  for (int i = 0; i < n; ++i) sample_xy[i] = xy(samples[i]);
  for (int j = 0; j < p; ++j) pool_xy[j] = xy(pool.entries[j]);
  const double inf = std::numeric_limits<double>::infinity();
  pool.near.resize(static_cast<size_t>(n) * p);
  pool.charge.resize(pool.near.size());
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < p; ++j) {
      const bool itself = j >= clusters ? j - clusters == i : j > 0 && samples[i] == pool.entries[j];
      pool.near[i * p + j] = itself ? inf : MeanPairDistance(sample_xy[i], pool_xy[j]);
      pool.charge[i * p + j] = AtTimeError(sample_xy[i], pool_xy[j]);
    }
  }
  return pool;
}

// Charges that differ by less than this are equal (sums of the same terms in another order):
// the lower pool entry keeps its place, so an entry no sample would pick leaves the cluster
// means in place rather than a rounding-noise choice among the samples.
constexpr double kTie = 1e-12;

bool InSet(const std::vector<int>& set, int j) { return std::find(set.begin(), set.end(), j) != set.end(); }

// Greedy: the last place tries every free entry (the median's charge is finite, so the first one
// tried is always taken until a lower one comes).
std::vector<int> GreedySet(const RiskPool& pool, int total) {
  std::vector<int> set = {0};
  while (static_cast<int>(set.size()) < total) {
    const size_t last = set.size();
    set.push_back(-1);
    double best = std::numeric_limits<double>::infinity();
    int best_j = -1;
    for (int j = 1; j < pool.p; ++j) {
      if (InSet(set, j)) continue;
      set[last] = j;
      const double c = pool.Cost(set);
      if (c < best - kTie) best = c, best_j = j;
    }
    set[last] = best_j;
  }
  return set;
}

// Swaps, in place: a place keeps a new entry only when it lowers the charge. False when a pass
// changed nothing.
bool SwapPass(const RiskPool& pool, std::vector<int>* set) {
  bool changed = false;
  for (size_t m = 1; m < set->size(); ++m) {
    double current = pool.Cost(*set);
    for (int j = 1; j < pool.p; ++j) {
      if (InSet(*set, j)) continue;
      const int kept = (*set)[m];
      (*set)[m] = j;
      const double c = pool.Cost(*set);
      if (c < current - kTie) {
        current = c, changed = true;
      } else {
        (*set)[m] = kept;
      }
    }
  }
  return changed;
}

}  // namespace

std::vector<Pairs> RiskCandidates(const std::vector<Pairs>& samples, int k,
                                  const std::function<Pairs(const Pairs&)>& to_xy, int passes) {
  if (samples.empty() || k < 1) return {};
  const RiskPool pool = MakeRiskPool(samples, k, to_xy);
  std::vector<int> set = GreedySet(pool, std::min(k, pool.p));
  for (int pass = 0; pass < passes; ++pass) {
    if (!SwapPass(pool, &set)) break;
  }
  std::vector<Pairs> out;
  for (int j : set) out.push_back(pool.entries[j]);
  if (!to_xy) RefineNearTerm(samples, &out);
  return out;
}

std::array<double, 2> GeometricMedian(const std::vector<std::array<double, 2>>& points) {
  if (points.empty()) return {0, 0};
  std::array<double, 2> y;
  std::vector<double> v(points.size());
  for (int axis = 0; axis < 2; ++axis) {
    for (size_t i = 0; i < points.size(); ++i) v[i] = points[i][axis];
    y[axis] = MedianOfValues(v);
  }
  for (int it = 0; it < 50; ++it) {
    double sw = 0, sx = 0, sy = 0;
    for (const auto& p : points) {
      const double w = 1 / std::max(std::hypot(p[0] - y[0], p[1] - y[1]), 1e-9);
      sw += w, sx += w * p[0], sy += w * p[1];
    }
    const std::array<double, 2> next = {sx / sw, sy / sw};
    const double step = std::hypot(next[0] - y[0], next[1] - y[1]);
    y = next;
    if (step < 1e-7) break;
  }
  return y;
}

void RefineNearTerm(const std::vector<Pairs>& samples, std::vector<Pairs>* candidates) {
  const int k = static_cast<int>(candidates->size());
  std::vector<std::vector<int>> group(k);
  for (int i = 0; i < static_cast<int>(samples.size()); ++i) {
    group[NearestCenter(samples[i], *candidates)].push_back(i);
  }
  std::vector<std::array<double, 2>> points;
  for (int c = 1; c < k; ++c) {
    if (group[c].size() < 2) continue;
    for (int w = 0; w < kRefinedWaypoints; ++w) {
      points.clear();
      for (int i : group[c]) points.push_back({samples[i][2 * w], samples[i][2 * w + 1]});
      const auto m = GeometricMedian(points);
      (*candidates)[c][2 * w] = m[0], (*candidates)[c][2 * w + 1] = m[1];
    }
  }
}

}  // namespace navidrive::driver
