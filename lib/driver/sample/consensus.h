// Consensus of sampled candidates (driver-sft predict --samples M): the M sampled outputs of one
// clip, each 12 pairs in the model's own output space (waypoints, or (a, kappa) actions), become
// K candidates — candidate 0 their coordinate-wise median, candidates 1..K-1 the means of the K-1
// other clusters of a k-means (ADE distance) in which candidate 0 is a center held fixed, largest
// cluster first. Pooling samples cancels the per-digit sampling noise that a single sample or the
// greedy decode keeps, and the median ignores the few wild samples that sampling at temperature 1
// draws (where a mean follows them); the other clusters keep the distinct modes (brake vs go,
// turn vs straight) apart for the min-of-K, and holding candidate 0 as a center spends none of
// them on the samples it already covers.
//
// Risk selection (the default) goes one step further: the samples are the model's own estimate of
// where the car goes, so they can score any set of K candidates the way eval-l2 scores them —
// each sample, taken as the ground truth, picks the candidate nearest to it by ADE (the paper's
// min-of-K rule) and is charged that candidate's mean at-time error at 1, 2 and 3 s (the table's
// Avg.). RiskCandidates keeps candidate 0 (the median) and chooses the K - 1 others from the
// cluster means and the samples themselves to lower that expected charge; then each of those
// takes, for its first 3 s, the geometric median of the samples that pick it (RefineNearTerm).
#pragma once

#include <array>
#include <functional>
#include <string_view>
#include <vector>

#include "driver/options.h"
#include "util/status.h"

namespace navidrive::driver {

using Pairs = std::array<double, kTargetValues>;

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

// How --samples M become K candidates (Selection, options.h): the clusters above, or risk selection.

// The mean at-time error of `candidate` against `truth` at 1, 2 and 3 s (waypoints 2, 4, 6).
double AtTimeError(const Pairs& truth, const Pairs& candidate);

// Risk selection. The pool is ConsensusCandidates(samples, k) followed by the samples; pool entry
// 0 (the median) is always candidate 0. The charge of a set S is the mean over the samples s of
// AtTimeError(s, c) where c is the member of S with the least MeanPairDistance to s (ties: the
// member placed first). A sample is never matched with itself — its own pool entry, or a cluster
// mean equal to it in all 24 values (a cluster of it alone) — which would charge 0 by
// construction; the median and the other samples stay open to it. The other members are
// added one at a time, each the pool entry that lowers the charge most (ties, within 1e-12: the
// lowest index, so where nothing helps the cluster means fill in); then, position by position, a
// member is replaced by any pool entry outside S that lowers the charge by more than 1e-12,
// until a pass changes nothing or `passes` passes have run. Distances and charges are
// taken between to_xy(pairs) — the identity for waypoints; actions integrate to waypoints first.
// Returns min(k, pool size) candidates in the order chosen, refined by RefineNearTerm when there
// is no to_xy (waypoints; a median of actions is not the median of where they drive); empty when
// there are no samples or k < 1. Deterministic.
std::vector<Pairs> RiskCandidates(const std::vector<Pairs>& samples, int k,
                                  const std::function<Pairs(const Pairs&)>& to_xy = nullptr, int passes = 10);

// The point with the least summed distance to `points` (Weiszfeld's iteration from their
// coordinate-wise median, distances floored at 1e-9 m, until a step moves it less than 1e-7 m or
// 50 steps); {0, 0} when there are none.
std::array<double, 2> GeometricMedian(const std::vector<std::array<double, 2>>& points);

// One pass over candidates 1..K-1 (candidate 0, the median, stays): the samples each go to the
// candidate nearest by MeanPairDistance (ties: the lower index), and a candidate that at least
// two of them picked takes, at each of its first kRefinedWaypoints waypoints, the geometric median
// of their points there. For that assignment this is where the at-time charge they expect at 1,
// 2 and 3 s is least (that point, and the ones in between, which keep the trajectory whole); the
// later waypoints, which decide most of the ADE pick, stay.
inline constexpr int kRefinedWaypoints = 6;  // 0.5 ... 3 s
void RefineNearTerm(const std::vector<Pairs>& samples, std::vector<Pairs>* candidates);

}  // namespace navidrive::driver
