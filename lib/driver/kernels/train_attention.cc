#include "driver/kernels/train_attention.h"

#include <algorithm>
#include <cstring>

#include "driver/kernels/cpu_gemm.h"
#include "driver/kernels/softmax_rows.h"

namespace navidrive::driver {

namespace {

// Pointers of one (row, head) pair: its L real positions start at row pad of b.
struct Pair {
  int64_t L = 0;
  const float *q = nullptr, *k = nullptr, *v = nullptr;  // in qkv, leading dimension 3 D
  int64_t row0 = 0;                                      // b * T + pad: the first real position
  int64_t head_col = 0;                                  // h * hd
};

Pair PairAt(const TrainAttentionShape& s, const float* qkv, int64_t b, int64_t h) {
  Pair p;
  const int64_t pad = std::clamp<int64_t>(s.pad[b], 0, s.T);
  p.L = s.T - pad;
  p.row0 = b * s.T + pad;
  p.head_col = h * s.hd();
  p.q = qkv + p.row0 * 3 * s.D + p.head_col;
  p.k = p.q + s.D;
  p.v = p.q + 2 * s.D;
  return p;
}

// Row i of the scores becomes the softmax over keys 0..i, zeros after.
void CausalSoftmax(float* rows, int64_t L, int64_t ld) {
  for (int64_t i = 0; i < L; ++i) {
    float* r = rows + i * ld;
    SoftmaxRows(r, i + 1, 0, 1);
    std::fill(r + i + 1, r + L, 0.0f);
  }
}

// dS = P o (dP - rowsum(P o dP)), in place over dP (both L x L, leading dimensions ldp / ld).
void SoftmaxBackward(const float* P, int64_t ldp, float* dP, int64_t ld, int64_t L) {
  for (int64_t i = 0; i < L; ++i) {
    const float* p = P + i * ldp;
    float* d = dP + i * ld;
    float dot = 0;
    for (int64_t j = 0; j <= i; ++j) dot += p[j] * d[j];
    for (int64_t j = 0; j <= i; ++j) d[j] = p[j] * (d[j] - dot);
    std::fill(d + i + 1, d + L, 0.0f);
  }
}

// The pair's softmax weights P [L, L] (leading dimension L) into `scratch`: the forward's and the
// backward's, the same code and so the same bits.
bool Weights(const TrainAttentionShape& s, const Pair& p, std::vector<float>* scratch) {
  const int64_t D3 = 3 * s.D;
  scratch->resize(static_cast<size_t>(p.L * p.L));
  float* P = scratch->data();
  if (!CpuGemm({false, true, p.L, p.L, s.hd(), s.scale, p.q, D3, p.k, D3, 0.0f, P, p.L, s.threads})) return false;
  CausalSoftmax(P, p.L, p.L);
  return true;
}

// Scratch of the calling thread, kept from call to call (its size follows the longest row).
std::vector<float>& Scratch(int which) {
  thread_local std::vector<float> buffers[2];
  return buffers[which];
}

}  // namespace

bool CausalAttentionForward(const TrainAttentionShape& s, const float* qkv, float* y) {
  const int64_t D3 = 3 * s.D, hd = s.hd();
  std::memset(y, 0, sizeof(float) * s.B * s.T * s.D);
  std::vector<float>& P = Scratch(0);
  for (int64_t b = 0; b < s.B; ++b) {
    for (int64_t h = 0; h < s.H; ++h) {
      const Pair p = PairAt(s, qkv, b, h);
      if (p.L == 0) continue;
      if (!Weights(s, p, &P)) return false;
      float* out = y + p.row0 * s.D + p.head_col;
      if (!CpuGemm({false, false, p.L, hd, p.L, 1.0f, P.data(), p.L, p.v, D3, 0.0f, out, s.D, s.threads})) return false;
    }
  }
  return true;
}

bool CausalAttentionBackward(const TrainAttentionShape& s, const float* qkv, const float* dy, float* dqkv) {
  const int64_t D3 = 3 * s.D, hd = s.hd();
  std::memset(dqkv, 0, sizeof(float) * s.B * s.T * D3);
  std::vector<float>& P = Scratch(0);
  std::vector<float>& dP = Scratch(1);
  for (int64_t b = 0; b < s.B; ++b) {
    for (int64_t h = 0; h < s.H; ++h) {
      const Pair p = PairAt(s, qkv, b, h);
      if (p.L == 0) continue;
      const int64_t L = p.L;
      if (!Weights(s, p, &P)) return false;
      dP.resize(static_cast<size_t>(L * L));
      const float* g = dy + p.row0 * s.D + p.head_col;
      float* dq = dqkv + p.row0 * D3 + p.head_col;
      float *dk = dq + s.D, *dv = dq + 2 * s.D;
      // dV = P^T dY; dP = dY V^T; dS in place; dQ = scale dS K; dK = scale dS^T Q
      if (!CpuGemm({true, false, L, hd, L, 1.0f, P.data(), L, g, s.D, 0.0f, dv, D3, s.threads})) return false;
      if (!CpuGemm({false, true, L, L, hd, 1.0f, g, s.D, p.v, D3, 0.0f, dP.data(), L, s.threads})) return false;
      SoftmaxBackward(P.data(), L, dP.data(), L, L);
      if (!CpuGemm({false, false, L, hd, L, s.scale, dP.data(), L, p.k, D3, 0.0f, dq, D3, s.threads})) return false;
      if (!CpuGemm({true, false, L, hd, L, s.scale, dP.data(), L, p.q, D3, 0.0f, dk, D3, s.threads})) return false;
    }
  }
  return true;
}

}  // namespace navidrive::driver
