// The shared-prefix decoder's attention loops and its matrix product against a second
// implementation here: plain loops in double over the keys / values in their natural layouts
// ([T, hd] per group, [G, hd] per row), the loops' transposed layouts built from the header's
// description.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "driver/kernels/attention_loops.h"
#include "driver/kernels/cpu_gemm.h"

namespace navidrive::driver {
namespace {

struct Case {
  int64_t groups, S, T, G, hd;
};

// Random inputs of one case in both layouts.
struct Inputs {
  explicit Inputs(const Case& c) : c(c) {
    L.groups = c.groups, L.S = c.S, L.T = c.T, L.Tp = RoundUpToKeyBlock(c.T), L.G = c.G;
    L.cap = RoundUpToKeyBlock(c.G + 5), L.hd = c.hd;
    const int64_t N = L.rows();
    std::mt19937 rng(static_cast<unsigned>(c.groups * 1000 + c.S * 100 + c.T * 10 + c.G + c.hd));
    std::normal_distribution<float> normal;
    auto fill = [&](std::vector<float>* v, size_t n) {
      v->resize(n);
      for (float& x : *v) x = normal(rng);
    };
    fill(&q, N * c.hd);
    fill(&pk, c.groups * c.T * c.hd);
    fill(&pv, c.groups * c.T * c.hd);
    fill(&gk, N * c.G * c.hd);
    fill(&gv, N * c.G * c.hd);
    fill(&att, N * L.width());
    // [groups, Tp / 16, hd, 16]; NaN past T, which no score may take up
    pkt.assign(c.groups * c.hd * L.Tp, std::numeric_limits<float>::quiet_NaN());
    for (int64_t g = 0; g < c.groups; ++g) {
      for (int64_t j = 0; j < c.T; ++j) {
        for (int64_t d = 0; d < c.hd; ++d) {
          pkt[((g * (L.Tp / 16) + j / 16) * c.hd + d) * 16 + j % 16] = pk[(g * c.T + j) * c.hd + d];
        }
      }
    }
    // the generated keys / values stored one step at a time, as the decoder does
    gkt.assign(N * c.hd * L.cap, std::numeric_limits<float>::quiet_NaN());
    gvc.assign(N * L.cap * c.hd, std::numeric_limits<float>::quiet_NaN());
    for (int64_t j = 0; j < c.G; ++j) {
      std::vector<float> k(N * c.hd), v(N * c.hd);
      for (int64_t n = 0; n < N; ++n) {
        for (int64_t d = 0; d < c.hd; ++d) {
          k[n * c.hd + d] = gk[(n * c.G + j) * c.hd + d];
          v[n * c.hd + d] = gv[(n * c.G + j) * c.hd + d];
        }
      }
      AttentionLayout step = L;
      step.G = j + 1;
      AppendGenerated(step, k.data(), v.data(), gkt.data(), gvc.data(), 0, N);
    }
  }
  Case c;
  AttentionLayout L;
  std::vector<float> q, pk, pv, gk, gv, att, pkt, gkt, gvc;
};

std::vector<Case> Cases() {
  return {{1, 1, 1, 1, 16}, {3, 6, 37, 17, 32}, {2, 8, 16, 16, 32}, {2, 13, 50, 70, 64},
          {4, 6, 132, 40, 32}, {2, 3, 9, 5, 24}, {1, 31, 20, 33, 32}, {2, 7, 15, 64, 16},
          // every remainder after the blocks of 8 (head size 16, 32) or 4 (64) rows
          {2, 5, 20, 9, 32},   {1, 11, 17, 3, 32}, {2, 12, 18, 4, 16}, {1, 6, 23, 2, 64}, {1, 2, 5, 1, 32},
          {1, 9, 10, 3, 32},   {1, 7, 12, 6, 64}};
}

std::string Name(const Case& c) {
  return "groups " + std::to_string(c.groups) + " S " + std::to_string(c.S) + " T " + std::to_string(c.T) + " G " +
         std::to_string(c.G) + " hd " + std::to_string(c.hd);
}

constexpr float kNotWritten = -12345.0f;

TEST(AttentionLoops, ScoresAreTheDotProductsWithTheKeysAndNothingElseIsWritten) {
  for (const Case& c : Cases()) {
    SCOPED_TRACE(Name(c));
    Inputs in(c);
    const AttentionLayout& L = in.L;
    const int64_t N = L.rows(), W = L.width();
    const float scale = 0.25f;
    std::vector<float> scores(N * W + 16, kNotWritten);
    PromptScores(L, in.q.data(), in.pkt.data(), scale, scores.data(), 0, L.groups);
    for (int64_t n = 0; n < N; ++n) {  // the prompt part alone so far
      for (int64_t j = c.T; j < W; ++j) ASSERT_EQ(scores[n * W + j], kNotWritten) << "row " << n << " key " << j;
    }
    GeneratedScores(L, in.q.data(), in.gkt.data(), scale, scores.data(), 0, N);
    for (int64_t n = 0; n < N; ++n) {
      const int64_t g = n / c.S;
      for (int64_t j = 0; j < W; ++j) {
        double want = 0;
        for (int64_t d = 0; d < c.hd; ++d) {
          const double k = j < c.T ? in.pk[(g * c.T + j) * c.hd + d] : in.gk[(n * c.G + j - c.T) * c.hd + d];
          want += static_cast<double>(in.q[n * c.hd + d]) * k;
        }
        ASSERT_NEAR(scores[n * W + j], scale * want, 1e-5 * (1 + std::abs(want))) << "row " << n << " key " << j;
      }
    }
    for (int64_t i = N * W; i < N * W + 16; ++i) EXPECT_EQ(scores[i], kNotWritten) << "past the last row: " << i;
  }
}

TEST(AttentionLoops, ValuesAreTheWeightedSumsOfBothParts) {
  for (const Case& c : Cases()) {
    SCOPED_TRACE(Name(c));
    Inputs in(c);
    const AttentionLayout& L = in.L;
    const int64_t N = L.rows(), W = L.width();
    std::vector<float> y(N * c.hd + 16, kNotWritten);
    PromptValues(L, in.att.data(), in.pv.data(), y.data(), 0, L.groups);
    AddGeneratedValues(L, in.att.data(), in.gvc.data(), y.data(), 0, N);
    for (int64_t n = 0; n < N; ++n) {
      const int64_t g = n / c.S;
      for (int64_t d = 0; d < c.hd; ++d) {
        double want = 0, mass = 0;
        for (int64_t j = 0; j < W; ++j) {
          const double v = j < c.T ? in.pv[(g * c.T + j) * c.hd + d] : in.gv[(n * c.G + j - c.T) * c.hd + d];
          want += static_cast<double>(in.att[n * W + j]) * v;
          mass += std::abs(static_cast<double>(in.att[n * W + j]) * v);
        }
        ASSERT_NEAR(y[n * c.hd + d], want, 1e-5 * (1 + mass)) << "row " << n << " dim " << d;
      }
    }
    for (int64_t i = N * c.hd; i < N * c.hd + 16; ++i) EXPECT_EQ(y[i], kNotWritten) << "past the last row: " << i;
  }
}

TEST(AttentionLoops, RangesSplitTheWorkWithoutChangingIt) {
  const Case c{5, 6, 40, 21, 32};
  Inputs in(c);
  const AttentionLayout& L = in.L;
  const int64_t N = L.rows(), W = L.width();
  std::vector<float> whole(N * W), parts(N * W);
  PromptScores(L, in.q.data(), in.pkt.data(), 1.0f, whole.data(), 0, L.groups);
  GeneratedScores(L, in.q.data(), in.gkt.data(), 1.0f, whole.data(), 0, N);
  for (int64_t g = 0; g < L.groups; ++g) PromptScores(L, in.q.data(), in.pkt.data(), 1.0f, parts.data(), g, g + 1);
  for (int64_t n = 0; n < N; n += 7) GeneratedScores(L, in.q.data(), in.gkt.data(), 1.0f, parts.data(), n, std::min(N, n + 7));
  EXPECT_EQ(whole, parts);
}

TEST(CpuGemm, IsTheProductOfTheTransposeAndAddsBetaC) {
  if (!HaveCpuGemm()) GTEST_SKIP() << "oneDNN's dnnl_sgemm is not loaded in this process: the decoder uses torch's product";
  for (auto [M, N, K] : {std::tuple<int64_t, int64_t, int64_t>{1, 1, 1}, {48, 384, 128}, {7, 33, 19}, {96, 128, 512}}) {
    SCOPED_TRACE("M " + std::to_string(M) + " N " + std::to_string(N) + " K " + std::to_string(K));
    std::mt19937 rng(static_cast<unsigned>(M + N + K));
    std::normal_distribution<float> normal;
    std::vector<float> A(M * K), B(N * K), C(M * N);
    for (float& x : A) x = normal(rng);
    for (float& x : B) x = normal(rng);
    for (float& x : C) x = normal(rng);
    const std::vector<float> C0 = C;
    ASSERT_TRUE(CpuGemmNT(M, N, K, A.data(), B.data(), 1.0f, C.data()));
    for (int64_t i = 0; i < M; ++i) {
      for (int64_t j = 0; j < N; ++j) {
        double want = C0[i * N + j], mass = std::abs(want);
        for (int64_t k = 0; k < K; ++k) {
          want += static_cast<double>(A[i * K + k]) * B[j * K + k];
          mass += std::abs(static_cast<double>(A[i * K + k]) * B[j * K + k]);
        }
        ASSERT_NEAR(C[i * N + j], want, 1e-5 * (1 + mass)) << i << ", " << j;
      }
    }
    ASSERT_TRUE(CpuGemmNT(M, N, K, A.data(), B.data(), 0.0f, C.data()));
    double want = 0;
    for (int64_t k = 0; k < K; ++k) want += static_cast<double>(A[k]) * B[k];
    EXPECT_NEAR(C[0], want, 1e-4 * (1 + std::abs(want))) << "beta 0 ignores what C held";
  }
}

}  // namespace
}  // namespace navidrive::driver
