// train --step fast (model/fast_step.h) against the reference it replaces, torch's autograd over
// the same modules: on one batch of left-padded rows of different lengths (and a row without
// padding), with ego prefix slots, the summed NLL and the gradient of every parameter agree to
// float rounding (the fast step runs the last block at the target-predicting positions only);
// and the attention kernel alone, over every query or a window of them, against a direct loop
// over its definition.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "driver/kernels/cpu_gemm.h"
#include "driver/kernels/train_attention.h"
#include "driver/model/batch.h"
#include "driver/model/fast_step.h"
#include "driver/model/lm_loss.h"

namespace navidrive::driver {
namespace {

ModelConfig SmallConfig() {
  ModelConfig c;
  c.vocab_size = 96, c.d_model = 64, c.n_layers = 2, c.n_heads = 4, c.d_ff = 256, c.context = 160;
  c.ego_tokens = 2;
  return c;
}

// Rows of the given lengths: <s>-free random ids, ego slots at 1..2, the last third supervised.
std::vector<Encoded> Rows(const std::vector<int>& lengths, int vocab) {
  std::mt19937 rng(7);
  std::vector<Encoded> rows;
  for (size_t i = 0; i < lengths.size(); ++i) {
    Encoded e;
    for (int j = 0; j < lengths[i]; ++j) e.ids.push_back(Tokenizer::kNumSpecial + static_cast<int>(rng() % (vocab - Tokenizer::kNumSpecial)));
    e.ego_begin = 1, e.ego_end = 3;
    e.target_begin = lengths[i] - lengths[i] / 3;
    e.example = static_cast<int>(i);
    rows.push_back(e);
  }
  return rows;
}

struct LossAndGrads {
  double loss = 0;
  std::vector<std::pair<std::string, torch::Tensor>> grads;
};

LossAndGrads LossAndGradients(bool fast, const std::vector<Encoded>& rows, Products products = Products::kFloat) {
  torch::manual_seed(3);
  DriverLM model(SmallConfig());
  model->fast_step = fast;
  model->products = products;
  torch::manual_seed(4);
  const torch::Tensor ego = torch::randn({static_cast<int64_t>(rows.size()), kNumEgoFeatures});
  Batch b = MakeBatch(RowPointers(rows), PrefixInputs{nullptr, &ego}, true);
  auto nll = SumNll(model, b);
  (nll / static_cast<double>(b.target_tokens)).backward();
  LossAndGrads out;
  out.loss = nll.item<double>();
  for (const auto& p : model->named_parameters()) {
    out.grads.emplace_back(p.key(), p.value().grad().defined() ? p.value().grad().clone() : torch::Tensor());
  }
  return out;
}

// The fast step's loss and gradients against the reference's, within `loss_tol` and `grad_tol`
// (relative to the loss and to each gradient's largest entry).
void CompareWithTheReference(Products products, double loss_tol, double grad_tol) {
  const std::vector<Encoded> rows = Rows({37, 50, 23, 150, 41}, SmallConfig().vocab_size);  // 150: three query tiles
  const LossAndGrads ref = LossAndGradients(false, rows), fast = LossAndGradients(true, rows, products);
  EXPECT_NEAR(fast.loss, ref.loss, loss_tol * std::abs(ref.loss));
  ASSERT_EQ(fast.grads.size(), ref.grads.size());
  int compared = 0;
  for (size_t i = 0; i < ref.grads.size(); ++i) {
    const auto& [name, g] = ref.grads[i];
    ASSERT_EQ(fast.grads[i].first, name);
    ASSERT_EQ(fast.grads[i].second.defined(), g.defined()) << name;
    if (!g.defined()) continue;
    const double scale = g.abs().max().item<double>();
    const double diff = (fast.grads[i].second - g).abs().max().item<double>();
    EXPECT_LE(diff, grad_tol * scale + 1e-9) << name << ": max |fast - reference| " << diff << " of max |g| " << scale;
    ++compared;
  }
  EXPECT_GE(compared, 20);  // every block's weights, the embeddings, the ego encoder
}

TEST(FastStep, LossAndGradientsMatchTheAutogradReference) {
  if (!HaveCpuGemm()) GTEST_SKIP() << "oneDNN's sgemm is not loaded: the fast step does not apply here";
  CompareWithTheReference(Products::kFloat, 1e-5, 1e-4);
}

// bfloat16 operands keep 8 significant bits (a relative 2^-9 per rounding), accumulated in float:
// the loss to 1e-3 and the gradients to 3 % of their largest entry.
TEST(FastStep, Bf16ProductsStayCloseToTheFloatReference) {
  if (!HaveCpuGemm() || !HaveCpuGemmBf16()) GTEST_SKIP() << "oneDNN's products are not loaded";
  CompareWithTheReference(Products::kBf16, 1e-3, 3e-2);
}

// The rounding against torch's own float -> bfloat16 conversion (to nearest, ties to even), over
// random values, exact ties, the edges of the range, infinities and NaN, at a length that leaves
// a tail past the 16-wide loop; subnormals become zeros of their sign (the CPU's conversion).
TEST(FastStep, Bf16RoundingMatchesTorchs) {
  std::mt19937 rng(5);
  std::normal_distribution<float> n(0, 100);
  std::vector<float> x(1000 + 7);
  for (auto& v : x) v = n(rng);
  const float specials[] = {0.0f, -0.0f, 1.0f + 1.0f / 256, 1.0f + 3.0f / 256, 3.4e38f, -3.4e38f, 1e-40f,
                            -1e-40f, INFINITY, -INFINITY, NAN};
  for (size_t i = 0; i < std::size(specials); ++i) x[x.size() - 1 - i] = x[i * 97] = specials[i];
  std::vector<uint16_t> got(x.size());
  ToBf16(x.data(), static_cast<int64_t>(x.size()), got.data());
  const auto want = torch::from_blob(x.data(), {static_cast<int64_t>(x.size())}).to(torch::kBFloat16).contiguous();
  const auto* w = reinterpret_cast<const uint16_t*>(want.data_ptr<at::BFloat16>());
  for (size_t i = 0; i < x.size(); ++i) {
    if (std::isnan(x[i])) {
      EXPECT_EQ(got[i] & 0x7f80u, 0x7f80u) << i;  // a NaN stays a NaN
      EXPECT_NE(got[i] & 0x7fu, 0u) << i;
    } else if (std::fpclassify(x[i]) == FP_SUBNORMAL) {
      EXPECT_EQ(got[i], std::signbit(x[i]) ? 0x8000u : 0u) << i;
    } else {
      EXPECT_EQ(got[i], w[i]) << "x[" << i << "] = " << x[i];
    }
  }
}

TEST(FastStep, LeftPaddingReadsPaddedRowsAndRefusesOthers) {
  auto v = torch::tensor({0, 0, 1, 1, 1, 1, 1, 1}, torch::kBool).view({2, 4});
  EXPECT_EQ(LeftPadding(v), (std::vector<int64_t>{2, 0}));
  auto holes = torch::tensor({0, 1, 0, 1}, torch::kBool).view({1, 4});
  EXPECT_TRUE(LeftPadding(holes).empty());
}

// The attention kernel against its definition, written as plain loops in double, with row b's
// queries from its real position first[b] on (empty: all): the earlier queries' outputs are zero
// and their dy (random here, not zero) reaches no gradient.
void CheckAttentionAgainstItsDefinition(int64_t T, const std::vector<int64_t>& first) {
  TrainAttentionShape s;
  s.B = 2, s.T = T, s.D = 8, s.H = 2, s.pad = {3, 0}, s.first = first;
  s.scale = 0.5f;
  const int64_t hd = s.hd(), D3 = 3 * s.D;
  std::mt19937 rng(11);
  std::normal_distribution<float> n(0, 1);
  std::vector<float> qkv(s.B * s.T * D3), dy(s.B * s.T * s.D), y(s.B * s.T * s.D), dqkv(qkv.size());
  for (auto& x : qkv) x = n(rng);
  for (auto& x : dy) x = n(rng);
  ASSERT_TRUE(CausalAttentionForward(s, qkv.data(), y.data()));
  ASSERT_TRUE(CausalAttentionBackward(s, qkv.data(), dy.data(), dqkv.data()));
  std::vector<double> want_dqkv(qkv.size(), 0.0);
  for (int64_t b = 0; b < s.B; ++b) {
    for (int64_t h = 0; h < s.H; ++h) {
      const int64_t p0 = s.pad[b], L = s.T - p0;
      auto at = [&](int64_t i, int64_t part, int64_t d) { return ((b * s.T + p0 + i) * D3) + part * s.D + h * hd + d; };
      for (int64_t i = 0; i < L; ++i) {
        if (!first.empty() && i < first[b]) {
          for (int64_t d = 0; d < hd; ++d) EXPECT_EQ(y[(b * s.T + p0 + i) * s.D + h * hd + d], 0.0f) << b << " " << i;
          continue;
        }
        std::vector<double> w(i + 1);
        double mx = -1e300, sum = 0;
        for (int64_t j = 0; j <= i; ++j) {
          double dot = 0;
          for (int64_t d = 0; d < hd; ++d) dot += double(qkv[at(i, 0, d)]) * qkv[at(j, 1, d)];
          w[j] = s.scale * dot;
          mx = std::max(mx, w[j]);
        }
        for (auto& x : w) sum += (x = std::exp(x - mx));
        for (auto& x : w) x /= sum;
        const float* g = &dy[(b * s.T + p0 + i) * s.D + h * hd];
        std::vector<double> dw(i + 1);
        double dot_wdw = 0;
        for (int64_t d = 0; d < hd; ++d) {
          double out = 0;
          for (int64_t j = 0; j <= i; ++j) out += w[j] * qkv[at(j, 2, d)];
          EXPECT_NEAR(y[(b * s.T + p0 + i) * s.D + h * hd + d], out, 1e-5) << b << " " << h << " " << i;
        }
        for (int64_t j = 0; j <= i; ++j) {
          for (int64_t d = 0; d < hd; ++d) {
            dw[j] += double(g[d]) * qkv[at(j, 2, d)];
            want_dqkv[at(j, 2, d)] += w[j] * g[d];
          }
          dot_wdw += w[j] * dw[j];
        }
        for (int64_t j = 0; j <= i; ++j) {
          const double ds = w[j] * (dw[j] - dot_wdw) * s.scale;
          for (int64_t d = 0; d < hd; ++d) {
            want_dqkv[at(i, 0, d)] += ds * qkv[at(j, 1, d)];
            want_dqkv[at(j, 1, d)] += ds * qkv[at(i, 0, d)];
          }
        }
      }
    }
  }
  for (size_t i = 0; i < qkv.size(); ++i) EXPECT_NEAR(dqkv[i], want_dqkv[i], 1e-4) << "dqkv[" << i << "]";
  // the pad rows of row 0: zero output, zero gradient
  for (int64_t j = 0; j < 3 * s.D; ++j) EXPECT_EQ(dqkv[j], 0.0f);
}

TEST(FastStep, AttentionKernelMatchesItsDefinition) {
  if (!HaveCpuGemm()) GTEST_SKIP() << "oneDNN's sgemm is not loaded";
  CheckAttentionAgainstItsDefinition(9, {});
}

// Rows longer than a query tile (64): the tiles' shares of dK / dV add up.
TEST(FastStep, AttentionKernelInQueryTilesMatchesItsDefinition) {
  if (!HaveCpuGemm()) GTEST_SKIP() << "oneDNN's sgemm is not loaded";
  CheckAttentionAgainstItsDefinition(150, {});
  CheckAttentionAgainstItsDefinition(150, {70, 5});
}

TEST(FastStep, AttentionKernelOverAQueryWindowMatchesItsDefinition) {
  if (!HaveCpuGemm()) GTEST_SKIP() << "oneDNN's sgemm is not loaded";
  CheckAttentionAgainstItsDefinition(9, {2, 5});
}

}  // namespace
}  // namespace navidrive::driver
