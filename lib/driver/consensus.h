// Consensus of sampled candidates (driver-sft predict --samples M): the M sampled outputs of one
// clip, each 12 pairs in the model's own output space (waypoints, or (a, kappa) actions), become
// K candidates — candidate 0 the mean of all M, candidates 1..K-1 the means of the K-1 other
// clusters of a k-means (ADE distance) in which candidate 0 is a center held fixed at that mean,
// largest cluster first. Averaging samples cancels the per-digit sampling noise that a single
// sample or the greedy decode keeps; the other clusters keep the distinct modes (brake vs go, turn
// vs straight) apart for the min-of-K, and holding the mean as a center spends none of them on
// the samples it already covers (min-of-6 at-time L2 at 3 s 0.948 -> 0.912 m on 300 traj-train
// hold-out clips of 24 samples, against k-means of the K-1 clusters alone).
#pragma once

#include <array>
#include <vector>

namespace navidrive::driver {

using Pairs = std::array<double, 24>;

// Mean displacement between two pair sequences (ADE when they are waypoints).
double MeanPairDistance(const Pairs& a, const Pairs& b);

// Candidate 0 = the mean of the samples; then min(k - 1, samples) more: seeded one by one with the
// sample farthest from every center so far (the mean first), then Lloyd iterations (each sample
// to its nearest center, the mean included; the free centers move to their members' mean; an
// emptied one stays) until the assignment is stable, at most `iterations`. Deterministic: ties go
// to the lower index. The free centers come largest cluster first (ties: the one seeded first).
// Empty when there are no samples or k < 1.
std::vector<Pairs> ConsensusCandidates(const std::vector<Pairs>& samples, int k, int iterations = 50);

}  // namespace navidrive::driver
