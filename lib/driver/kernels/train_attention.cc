#include "driver/kernels/train_attention.h"

#include <algorithm>
#include <cstring>

#include "driver/kernels/cpu_gemm.h"
#include "driver/kernels/softmax_rows.h"

namespace navidrive::driver {

namespace {

// Pointers of one (row, head) pair: its L real positions start at row pad of b, its Lq queries
// are the last Lq of them (positions first .. L - 1, first = L - Lq).
struct Pair {
  int64_t L = 0, Lq = 0;
  const float *q = nullptr, *k = nullptr, *v = nullptr;  // in qkv, leading dimension 3 D (q: the first query's)
  int64_t row0 = 0;                                      // b * T + pad: the first real position
  int64_t q_row0 = 0;                                    // row0 + first: the first query's
  int64_t head_col = 0;                                  // h * hd
  int64_t first() const { return L - Lq; }
};

Pair PairAt(const TrainAttentionShape& s, const float* qkv, int64_t b, int64_t h) {
  Pair p;
  const int64_t pad = std::clamp<int64_t>(s.pad[b], 0, s.T);
  p.L = s.T - pad;
  p.Lq = p.L - (s.first.empty() ? 0 : std::clamp<int64_t>(s.first[b], 0, p.L));
  p.row0 = b * s.T + pad;
  p.q_row0 = p.row0 + p.first();
  p.head_col = h * s.hd();
  p.k = qkv + p.row0 * 3 * s.D + p.head_col + s.D;
  p.v = p.k + s.D;
  p.q = qkv + p.q_row0 * 3 * s.D + p.head_col;
  return p;
}

// The pair's queries in tiles of up to kQueryTile rows, each tile a pair of its own over the keys
// its last query sees: causal attention then skips most of the scores above the diagonal (at 206
// positions, 28 % of the products with tiles of 64) in products still large enough for oneDNN.
constexpr int64_t kQueryTile = 64;

std::vector<Pair> Tiles(const Pair& p, int64_t D3) {
  std::vector<Pair> tiles;
  for (int64_t r0 = 0; r0 < p.Lq; r0 += kQueryTile) {
    const int64_t r1 = std::min(p.Lq, r0 + kQueryTile);
    Pair t = p;
    t.L = p.first() + r1;
    t.Lq = r1 - r0;
    t.q = p.q + r0 * D3;
    t.q_row0 = p.q_row0 + r0;
    tiles.push_back(t);
  }
  return tiles;
}

// Row r of the Lq x L scores (query first + r) becomes the softmax over keys 0..first + r, zeros
// after.
void CausalSoftmax(float* rows, const Pair& p, int64_t ld) {
  for (int64_t r = 0; r < p.Lq; ++r) {
    float* row = rows + r * ld;
    const int64_t keys = p.first() + r + 1;
    SoftmaxRows(row, keys, 0, 1);
    std::fill(row + keys, row + p.L, 0.0f);
  }
}

// dS = P o (dP - rowsum(P o dP)), in place over dP (both Lq x L, leading dimensions ldp / ld).
void SoftmaxBackward(const float* P, int64_t ldp, float* dP, int64_t ld, const Pair& pair) {
  for (int64_t r = 0; r < pair.Lq; ++r) {
    const float* p = P + r * ldp;
    float* d = dP + r * ld;
    const int64_t keys = pair.first() + r + 1;
    float dot = 0;
    for (int64_t j = 0; j < keys; ++j) dot += p[j] * d[j];
    for (int64_t j = 0; j < keys; ++j) d[j] = p[j] * (d[j] - dot);
    std::fill(d + keys, d + pair.L, 0.0f);
  }
}

// The pair's softmax weights P [Lq, L] (leading dimension L) into `scratch`: the forward's and the
// backward's, the same code and so the same bits.
bool Weights(const TrainAttentionShape& s, const Pair& p, std::vector<float>* scratch) {
  const int64_t D3 = 3 * s.D;
  scratch->resize(static_cast<size_t>(p.Lq * p.L));
  float* P = scratch->data();
  if (!CpuGemm({false, true, p.Lq, p.L, s.hd(), s.scale, p.q, D3, p.k, D3, 0.0f, P, p.L, s.threads})) return false;
  CausalSoftmax(P, p, p.L);
  return true;
}

// Scratch of the calling thread, kept from call to call (its size follows the longest row).
std::vector<float>& Scratch(int which) {
  thread_local std::vector<float> buffers[2];
  return buffers[which];
}

// y's rows of the tile's queries = P V.
bool ForwardTile(const TrainAttentionShape& s, const Pair& p, float* y) {
  std::vector<float>& P = Scratch(0);
  if (!Weights(s, p, &P)) return false;
  float* out = y + p.q_row0 * s.D + p.head_col;
  return CpuGemm({false, false, p.Lq, s.hd(), p.L, 1.0f, P.data(), p.L, p.v, 3 * s.D, 0.0f, out, s.D, s.threads});
}

// The tile's share of dqkv: its queries' dQ, and its part of its keys' dK and dV (added).
bool BackwardTile(const TrainAttentionShape& s, const Pair& p, const float* dy, float* dqkv) {
  const int64_t D3 = 3 * s.D, hd = s.hd(), L = p.L, Lq = p.Lq;
  std::vector<float>& P = Scratch(0);
  std::vector<float>& dP = Scratch(1);
  if (!Weights(s, p, &P)) return false;
  dP.resize(static_cast<size_t>(Lq * L));
  const float* g = dy + p.q_row0 * s.D + p.head_col;
  float* dq = dqkv + p.q_row0 * D3 + p.head_col;
  float* dk = dqkv + p.row0 * D3 + p.head_col + s.D;
  float* dv = dk + s.D;
  // dV += P^T dY; dP = dY V^T; dS in place; dQ = scale dS K; dK += scale dS^T Q
  if (!CpuGemm({true, false, L, hd, Lq, 1.0f, P.data(), L, g, s.D, 1.0f, dv, D3, s.threads})) return false;
  if (!CpuGemm({false, true, Lq, L, hd, 1.0f, g, s.D, p.v, D3, 0.0f, dP.data(), L, s.threads})) return false;
  SoftmaxBackward(P.data(), L, dP.data(), L, p);
  if (!CpuGemm({false, false, Lq, hd, L, s.scale, dP.data(), L, p.k, D3, 0.0f, dq, D3, s.threads})) return false;
  return CpuGemm({true, false, L, hd, Lq, s.scale, dP.data(), L, p.q, D3, 1.0f, dk, D3, s.threads});
}

}  // namespace

bool CausalAttentionForward(const TrainAttentionShape& s, const float* qkv, float* y) {
  std::memset(y, 0, sizeof(float) * s.B * s.T * s.D);
  for (int64_t b = 0; b < s.B; ++b) {
    for (int64_t h = 0; h < s.H; ++h) {
      for (const Pair& t : Tiles(PairAt(s, qkv, b, h), 3 * s.D)) {
        if (!ForwardTile(s, t, y)) return false;
      }
    }
  }
  return true;
}

bool CausalAttentionBackward(const TrainAttentionShape& s, const float* qkv, const float* dy, float* dqkv) {
  std::memset(dqkv, 0, sizeof(float) * s.B * s.T * 3 * s.D);
  for (int64_t b = 0; b < s.B; ++b) {
    for (int64_t h = 0; h < s.H; ++h) {
      for (const Pair& t : Tiles(PairAt(s, qkv, b, h), 3 * s.D)) {
        if (!BackwardTile(s, t, dy, dqkv)) return false;
      }
    }
  }
  return true;
}

}  // namespace navidrive::driver
