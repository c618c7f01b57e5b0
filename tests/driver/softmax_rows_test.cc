// The decoder's softmax against the softmax computed here in double, on every way this CPU runs.
#include "driver/kernels/softmax_rows.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace navidrive::driver {
namespace {

constexpr SoftmaxIsa kIsas[] = {SoftmaxIsa::kAvx512, SoftmaxIsa::kAvx2, SoftmaxIsa::kScalar};
const char* Name(SoftmaxIsa isa) {
  return isa == SoftmaxIsa::kAvx512 ? "avx512" : isa == SoftmaxIsa::kAvx2 ? "avx2" : "scalar";
}

std::vector<double> Expected(const float* x, int64_t W) {
  double top = x[0];
  for (int64_t j = 1; j < W; ++j) top = std::max(top, static_cast<double>(x[j]));
  std::vector<double> e(static_cast<size_t>(W));
  double sum = 0;
  for (int64_t j = 0; j < W; ++j) sum += e[j] = std::exp(static_cast<double>(x[j]) - top);
  for (double& v : e) v /= sum;
  return e;
}

// Widths around the vector sizes and the decoder's (132 prompt + 80 generated keys); scores of
// spread 4 with a quarter masked at -1e9, as the decoder's padding.
TEST(SoftmaxRows, IsTheSoftmaxOfEachRow) {
  std::mt19937 rng(7);
  std::normal_distribution<float> normal(0.0f, 4.0f);
  std::bernoulli_distribution masked(0.25);
  for (SoftmaxIsa isa : kIsas) {
    if (!CpuRuns(isa)) {
      std::printf("SoftmaxRows: this CPU does not run %s; not tested\n", Name(isa));
      continue;
    }
    for (int64_t W : {1, 2, 7, 8, 9, 15, 16, 17, 31, 33, 212}) {
      const int64_t N = 5;
      std::vector<float> rows(static_cast<size_t>(N * W));
      for (float& x : rows) x = masked(rng) ? -1e9f : normal(rng);
      rows[0] = 3.0f;  // row 0 has a key to attend to
      const std::vector<float> in = rows;
      SoftmaxRowsOn(isa, rows.data(), W, 0, N);
      for (int64_t n = 0; n < N; ++n) {
        const std::vector<double> want = Expected(in.data() + n * W, W);
        double total = 0;
        for (int64_t j = 0; j < W; ++j) {
          const float got = rows[n * W + j];
          EXPECT_NEAR(got, want[j], 2e-6 * want[j] + 1e-9) << Name(isa) << " W " << W << " row " << n << " key " << j;
          total += got;
        }
        EXPECT_NEAR(total, 1.0, 1e-5) << Name(isa) << " W " << W << " row " << n;
      }
    }
  }
}

TEST(SoftmaxRows, ARowThatIsAllMaskIsUniformAndOtherRowsAreLeft) {
  for (SoftmaxIsa isa : kIsas) {
    if (!CpuRuns(isa)) continue;
    const int64_t W = 19;
    std::vector<float> rows(3 * W, -1e9f);
    for (int64_t j = 0; j < W; ++j) rows[j] = rows[2 * W + j] = static_cast<float>(j);
    SoftmaxRowsOn(isa, rows.data(), W, 1, 2);
    for (int64_t j = 0; j < W; ++j) {
      EXPECT_FLOAT_EQ(rows[W + j], 1.0f / W) << Name(isa);
      EXPECT_EQ(rows[j], static_cast<float>(j)) << Name(isa) << ": row 0 is outside [1, 2)";
      EXPECT_EQ(rows[2 * W + j], static_cast<float>(j)) << Name(isa) << ": row 2 is outside [1, 2)";
    }
  }
}

// The dispatching entry point is one of the three.
TEST(SoftmaxRows, TheDefaultIsTheWidestTheCpuRuns) {
  const SoftmaxIsa widest = CpuRuns(SoftmaxIsa::kAvx512) ? SoftmaxIsa::kAvx512
                            : CpuRuns(SoftmaxIsa::kAvx2) ? SoftmaxIsa::kAvx2
                                                         : SoftmaxIsa::kScalar;
  std::vector<float> a = {0.5f, -1.0f, 2.0f, 0.25f, 3.0f, -2.5f, 1.0f, 0.0f, 1.5f, -0.5f, 2.5f};
  std::vector<float> b = a;
  SoftmaxRows(a.data(), static_cast<int64_t>(a.size()), 0, 1);
  SoftmaxRowsOn(widest, b.data(), static_cast<int64_t>(b.size()), 0, 1);
  EXPECT_EQ(a, b) << Name(widest);
}

}  // namespace
}  // namespace navidrive::driver
