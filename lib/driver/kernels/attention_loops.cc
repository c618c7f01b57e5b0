#include "driver/kernels/attention_loops.h"

#include <algorithm>
#include <cstring>

namespace navidrive::driver {

namespace {

// Sixteen floats: one AVX-512 register, two AVX2 ones, four SSE ones. The helpers taking and
// returning them are inlined into each clone, so the baseline's ABI for them never applies.
#pragma GCC diagnostic ignored "-Wpsabi"
typedef float F16 __attribute__((vector_size(64)));
static_assert(kKeyBlock == 16, "a key block is one F16");

#define NAVI_INLINE __attribute__((always_inline)) inline
#define NAVI_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))

NAVI_INLINE F16 Load(const float* p) {
  F16 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// The first n (<= 16) floats of v.
NAVI_INLINE void Store(float* p, const F16& v, int64_t n) {
  if (n == kKeyBlock) {
    std::memcpy(p, &v, sizeof v);
  } else {
    std::memcpy(p, &v, static_cast<size_t>(n) * sizeof(float));
  }
}

// RB rows of one group (queries q, hd apart; scores out, W apart) against the prompt's keys kt.
template <int RB>
NAVI_INLINE void PromptScoreRows(const AttentionLayout& L, const float* q, const float* kt, float scale, float* out,
                                 int64_t W) {
  const int64_t hd = L.hd;
  for (int64_t j = 0; j < L.T; j += kKeyBlock) {
    F16 acc[RB] = {};
    const float* k = kt + j * hd;  // the block of keys j .. j + 15
    for (int64_t d = 0; d < hd; ++d, k += kKeyBlock) {
      const F16 kv = Load(k);
      for (int r = 0; r < RB; ++r) acc[r] += q[r * hd + d] * kv;
    }
    const int64_t n = std::min(kKeyBlock, L.T - j);
    for (int r = 0; r < RB; ++r) Store(out + r * W + j, acc[r] * scale, n);
  }
}

// NB key blocks of one row (kt: the first, out: its first key's score): at most `valid` scores
// written.
template <int NB>
NAVI_INLINE void GeneratedScoreBlocks(const AttentionLayout& L, const float* qn, const float* kt, float scale,
                                      float* out, int64_t valid) {
  const int64_t block = L.hd * kKeyBlock;
  F16 acc[NB] = {};
  for (int64_t d = 0; d < L.hd; ++d, kt += kKeyBlock) {
    for (int b = 0; b < NB; ++b) acc[b] += qn[d] * Load(kt + b * block);
  }
  for (int b = 0; b < NB; ++b) Store(out + b * kKeyBlock, acc[b] * scale, std::min(kKeyBlock, valid - b * kKeyBlock));
}

// RB rows of one group (weights att, W apart; y, hd apart) over the prompt's values pv, hd = 16 HDV.
template <int RB, int HDV>
NAVI_INLINE void PromptValueRows(const AttentionLayout& L, const float* att, int64_t W, const float* pv, float* y) {
  constexpr int64_t hd = HDV * kKeyBlock;
  F16 acc[RB][HDV] = {};
  for (int64_t j = 0; j < L.T; ++j, pv += hd) {
    F16 v[HDV];
    for (int h = 0; h < HDV; ++h) v[h] = Load(pv + h * kKeyBlock);
    for (int r = 0; r < RB; ++r) {
      const float a = att[r * W + j];
      for (int h = 0; h < HDV; ++h) acc[r][h] += a * v[h];
    }
  }
  for (int r = 0; r < RB; ++r) {
    for (int h = 0; h < HDV; ++h) Store(y + r * hd + h * kKeyBlock, acc[r][h], kKeyBlock);
  }
}

// One row: y += sum_j a[j] * v[j], in two interleaved partial sums.
template <int HDV>
NAVI_INLINE void GeneratedValueRow(const float* a, const float* v, int64_t G, float* y) {
  constexpr int64_t hd = HDV * kKeyBlock;
  F16 even[HDV], odd[HDV] = {};
  for (int h = 0; h < HDV; ++h) even[h] = Load(y + h * kKeyBlock);
  int64_t j = 0;
  for (; j + 2 <= G; j += 2, v += 2 * hd) {
    for (int h = 0; h < HDV; ++h) {
      even[h] += a[j] * Load(v + h * kKeyBlock);
      odd[h] += a[j + 1] * Load(v + hd + h * kKeyBlock);
    }
  }
  if (j < G) {
    for (int h = 0; h < HDV; ++h) even[h] += a[j] * Load(v + h * kKeyBlock);
  }
  for (int h = 0; h < HDV; ++h) Store(y + h * kKeyBlock, even[h] + odd[h], kKeyBlock);
}

template <int HDV>
NAVI_INLINE void PromptValueGroup(const AttentionLayout& L, const float* att, const float* pv, float* y) {
  // RB x HDV accumulators stay within the 32 vector registers of AVX-512
  constexpr int kRows = HDV >= 4 ? 4 : 8;
  const int64_t W = L.width(), hd = L.hd;
  int64_t r = 0;
  for (; r + kRows <= L.S; r += kRows) PromptValueRows<kRows, HDV>(L, att + r * W, W, pv, y + r * hd);
  // the rest in one block too (at --k 6 and a head size of 32, all 6 rows): each value read once
  const float* a = att + r * W;
  float* yr = y + r * hd;
  switch (L.S - r) {
    case 7: PromptValueRows<7, HDV>(L, a, W, pv, yr); break;
    case 6: PromptValueRows<6, HDV>(L, a, W, pv, yr); break;
    case 5: PromptValueRows<5, HDV>(L, a, W, pv, yr); break;
    case 4: PromptValueRows<4, HDV>(L, a, W, pv, yr); break;
    case 3: PromptValueRows<3, HDV>(L, a, W, pv, yr); break;
    case 2: PromptValueRows<2, HDV>(L, a, W, pv, yr); break;
    case 1: PromptValueRows<1, HDV>(L, a, W, pv, yr); break;
    default: break;
  }
}

}  // namespace

NAVI_CLONES void PromptScores(const AttentionLayout& L, const float* q, const float* prompt_kt, float scale,
                              float* scores, int64_t g0, int64_t g1) {
  const int64_t W = L.width(), hd = L.hd;
  for (int64_t g = g0; g < g1; ++g) {
    const float* kt = prompt_kt + g * hd * L.Tp;
    const float* qg = q + g * L.S * hd;
    float* out = scores + g * L.S * W;
    int64_t r = 0;
    for (; r + 8 <= L.S; r += 8) PromptScoreRows<8>(L, qg + r * hd, kt, scale, out + r * W, W);
    const float* qr = qg + r * hd;
    float* o = out + r * W;
    switch (L.S - r) {
      case 7: PromptScoreRows<7>(L, qr, kt, scale, o, W); break;
      case 6: PromptScoreRows<6>(L, qr, kt, scale, o, W); break;
      case 5: PromptScoreRows<5>(L, qr, kt, scale, o, W); break;
      case 4: PromptScoreRows<4>(L, qr, kt, scale, o, W); break;
      case 3: PromptScoreRows<3>(L, qr, kt, scale, o, W); break;
      case 2: PromptScoreRows<2>(L, qr, kt, scale, o, W); break;
      case 1: PromptScoreRows<1>(L, qr, kt, scale, o, W); break;
      default: break;
    }
  }
}

NAVI_CLONES void GeneratedScores(const AttentionLayout& L, const float* q, const float* gen_kt, float scale,
                                 float* scores, int64_t n0, int64_t n1) {
  const int64_t W = L.width(), hd = L.hd, blocks = (L.G + kKeyBlock - 1) / kKeyBlock;
  for (int64_t n = n0; n < n1; ++n) {
    const float* qn = q + n * hd;
    const float* kt = gen_kt + n * hd * L.cap;
    float* out = scores + n * W + L.T;
    int64_t b = 0;
    for (; b + 4 <= blocks; b += 4) {
      const int64_t j = b * kKeyBlock;
      GeneratedScoreBlocks<4>(L, qn, kt + j * hd, scale, out + j, L.G - j);
    }
    const int64_t j = b * kKeyBlock;
    switch (blocks - b) {
      case 3: GeneratedScoreBlocks<3>(L, qn, kt + j * hd, scale, out + j, L.G - j); break;
      case 2: GeneratedScoreBlocks<2>(L, qn, kt + j * hd, scale, out + j, L.G - j); break;
      case 1: GeneratedScoreBlocks<1>(L, qn, kt + j * hd, scale, out + j, L.G - j); break;
      default: break;
    }
  }
}

NAVI_CLONES void PromptValues(const AttentionLayout& L, const float* att, const float* prompt_v, float* y, int64_t g0,
                              int64_t g1) {
  const int64_t W = L.width(), hd = L.hd;
  for (int64_t g = g0; g < g1; ++g) {
    const float* a = att + g * L.S * W;
    const float* pv = prompt_v + g * L.T * hd;
    float* yg = y + g * L.S * hd;
    switch (hd) {
      case 16: PromptValueGroup<1>(L, a, pv, yg); break;
      case 32: PromptValueGroup<2>(L, a, pv, yg); break;
      case 64: PromptValueGroup<4>(L, a, pv, yg); break;
      default:  // any other head size: one row, one float at a time
        for (int64_t r = 0; r < L.S; ++r) {
          for (int64_t d = 0; d < hd; ++d) {
            float sum = 0;
            for (int64_t j = 0; j < L.T; ++j) sum += a[r * W + j] * pv[j * hd + d];
            yg[r * hd + d] = sum;
          }
        }
    }
  }
}

NAVI_CLONES void AddGeneratedValues(const AttentionLayout& L, const float* att, const float* gen_v, float* y,
                                    int64_t n0, int64_t n1) {
  const int64_t W = L.width(), hd = L.hd;
  for (int64_t n = n0; n < n1; ++n) {
    const float* a = att + n * W + L.T;
    const float* v = gen_v + n * L.cap * hd;
    float* yn = y + n * hd;
    switch (hd) {
      case 16: GeneratedValueRow<1>(a, v, L.G, yn); break;
      case 32: GeneratedValueRow<2>(a, v, L.G, yn); break;
      case 64: GeneratedValueRow<4>(a, v, L.G, yn); break;
      default:
        for (int64_t j = 0; j < L.G; ++j) {
          for (int64_t d = 0; d < hd; ++d) yn[d] += a[j] * v[j * hd + d];
        }
    }
  }
}

void AppendGenerated(const AttentionLayout& L, const float* k, const float* v, float* gen_kt, float* gen_v, int64_t n0,
                     int64_t n1) {
  const int64_t hd = L.hd, at = L.G - 1;
  for (int64_t n = n0; n < n1; ++n) {
    float* kt = gen_kt + n * hd * L.cap + (at / kKeyBlock) * hd * kKeyBlock + at % kKeyBlock;
    for (int64_t d = 0; d < hd; ++d) kt[d * kKeyBlock] = k[n * hd + d];
    std::memcpy(gen_v + (n * L.cap + at) * hd, v + n * hd, static_cast<size_t>(hd) * sizeof(float));
  }
}

}  // namespace navidrive::driver
