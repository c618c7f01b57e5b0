// Internal to lib/driver (torch-free): the attention of one step of the shared-prefix decoder
// (sampler.h) over host memory, as register-blocked loops. Rows n = (group g, sample s), g = (prompt,
// head), N = groups * S; row n's query is q[n * hd, ...]. The keys are stored transposed, so that
// a vector register holds one dimension of 16 consecutive keys and a score needs no horizontal sum
// (in blocks of 16 keys, each block's floats contiguous, so that a block streams from memory),
// and the S rows of a group read each of the prompt's keys / values once per block of up to 8 rows.
//
// Layouts (floats, row-major):
//   prompt keys, transposed by blocks of 16: [groups, Tp / kKeyBlock, hd, kKeyBlock] (key j at
//                               [j / 16, d, j % 16]), Tp = T rounded up to kKeyBlock
//                               (past T: anything, read into vector lanes that are not stored)
//   prompt values:              [groups, T, hd]
//   generated keys, transposed by blocks of 16: [N, cap / kKeyBlock, hd, kKeyBlock] (key j of a row
//                               at [j / 16, d, j % 16]), cap a multiple of kKeyBlock (unwritten:
//                               anything, as past T above)
//   generated values:           [N, cap, hd]
//   scores / weights:           [N, W], W = T + G: the prompt's T keys, then the row's G generated
//   y:                          [N, hd]
// Each function takes a range of groups or rows, for the caller's parallel loop. Cloned for
// x86-64-v4 (AVX-512) and v3 (AVX2 with FMA) with runtime dispatch; the results differ between the
// clones in their last bits (fused multiply-adds).
#pragma once

#include <cstdint>

namespace navidrive::driver {

constexpr int64_t kKeyBlock = 16;
// Rows per task of the callers' parallel loops over rows: enough work to cover the hand-off.
constexpr int64_t kRowsPerTask = 16;
inline int64_t RoundUpToKeyBlock(int64_t n) { return (n + kKeyBlock - 1) / kKeyBlock * kKeyBlock; }

struct AttentionLayout {
  int64_t groups = 0;  // prompts x heads
  int64_t S = 1;       // rows per group
  int64_t T = 0, Tp = 0;
  int64_t G = 0, cap = 0;
  int64_t hd = 0;
  int64_t rows() const { return groups * S; }
  int64_t width() const { return T + G; }
};

// scores[n, 0 .. T) = scale * q[n] . prompt key j, for the rows of groups [g0, g1).
void PromptScores(const AttentionLayout& L, const float* q, const float* prompt_kt, float scale, float* scores,
                  int64_t g0, int64_t g1);
// scores[n, T .. T + G) = scale * q[n] . row n's generated key j, rows [n0, n1).
void GeneratedScores(const AttentionLayout& L, const float* q, const float* gen_kt, float scale, float* scores,
                     int64_t n0, int64_t n1);
// y[n] = sum_j<T att[n, j] * prompt value j, for the rows of groups [g0, g1).
void PromptValues(const AttentionLayout& L, const float* att, const float* prompt_v, float* y, int64_t g0, int64_t g1);
// y[n] += sum_j<G att[n, T + j] * row n's generated value j, rows [n0, n1).
void AddGeneratedValues(const AttentionLayout& L, const float* att, const float* gen_v, float* y, int64_t n0,
                        int64_t n1);
// Row n's key k[n] / value v[n] ([N, hd] each) stored as its generated key / value G - 1, rows [n0, n1).
void AppendGenerated(const AttentionLayout& L, const float* k, const float* v, float* gen_kt, float* gen_v, int64_t n0,
                     int64_t n1);

}  // namespace navidrive::driver
