// Consensus of sampled candidates (driver-sft predict --samples M): the M sampled outputs of one
// clip, each 12 pairs in the model's own output space (waypoints, or (a, kappa) actions), become
// K candidates — candidate 0 the mean of all M, candidates 1..K-1 the means of K-1 clusters of
// them (k-means in ADE distance, largest cluster first). Averaging samples cancels the
// per-digit sampling noise that a single sample or the greedy decode keeps; the cluster means
// keep the distinct modes (brake vs go, turn vs straight) apart for the min-of-K.
#pragma once

#include <array>
#include <vector>

namespace navidrive::driver {

using Pairs = std::array<double, 24>;

// Mean displacement between two pair sequences (ADE when they are waypoints).
double MeanPairDistance(const Pairs& a, const Pairs& b);

// k-means with min(k, samples.size()) clusters: farthest-point initialization from the medoid
// (the sample with the least summed distance to the others), then Lloyd iterations until the
// assignment is stable (at most `iterations`). Deterministic: ties go to the lower index.
// Returns the cluster means, largest cluster first (ties: the cluster seeded first).
std::vector<Pairs> ClusterMeans(const std::vector<Pairs>& samples, int k, int iterations = 50);

// Candidate 0 = mean of all samples; then ClusterMeans(samples, k - 1). Empty when no samples.
std::vector<Pairs> ConsensusCandidates(const std::vector<Pairs>& samples, int k);

}  // namespace navidrive::driver
