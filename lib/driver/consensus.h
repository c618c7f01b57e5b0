// Consensus of sampled candidates (driver-sft predict --samples M): the M sampled outputs of one
// clip, each 12 pairs in the model's own output space (waypoints, or (a, kappa) actions), become
// K candidates — candidate 0 their coordinate-wise median, candidates 1..K-1 the means of the K-1
// other clusters of a k-means (ADE distance) in which candidate 0 is a center held fixed, largest
// cluster first. Pooling samples cancels the per-digit sampling noise that a single sample or the
// greedy decode keeps, and the median ignores the few wild samples that sampling at temperature 1
// draws (where a mean follows them); the other clusters keep the distinct modes (brake vs go,
// turn vs straight) apart for the min-of-K, and holding candidate 0 as a center spends none of
// them on the samples it already covers.
#pragma once

#include <array>
#include <vector>

namespace navidrive::driver {

using Pairs = std::array<double, 24>;

// Mean displacement between two pair sequences (ADE when they are waypoints).
double MeanPairDistance(const Pairs& a, const Pairs& b);

// Candidate 0 = the coordinate-wise median of the samples (for an even count the mean of the two
// middle values); then min(k - 1, samples) more: seeded one by one with the sample farthest from
// every center so far (the median first), then Lloyd iterations (each sample to its nearest
// center, the median included; the free centers move to their members' mean; an emptied one
// stays) until the assignment is stable, at most `iterations`. Deterministic: ties go to the
// lower index. The free centers come largest cluster first (ties: the one seeded first). Empty
// when there are no samples or k < 1.
std::vector<Pairs> ConsensusCandidates(const std::vector<Pairs>& samples, int k, int iterations = 50);

}  // namespace navidrive::driver
