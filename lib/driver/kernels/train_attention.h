// Internal to lib/driver (torch-free): causal self-attention of the training step, forward and
// backward, over left-padded rows of fused query / key / value projections, by oneDNN products
// (cpu_gemm.h) on each (row, head) pair's real positions only: row b's first pad[b] positions are
// padding, attend to nothing and get a zero output and zero gradients (their outputs reach no
// loss in the reference model either: no real position attends to a pad key). A pair's queries
// go in tiles of 64, each over the keys its last query sees, so most of the scores above the
// causal diagonal are never computed.
//
// Layouts (floats, row-major): qkv [B, T, 3 D] (the queries of head h at columns h hd, its keys at
// D + h hd, its values at 2 D + h hd, hd = D / H); y / dy [B, T, D] (head h at columns h hd).
// The softmax weights are not kept: the backward recomputes each tile's weights by the same
// code (the same bits) into a scratch buffer, so memory stays O(B T D) whatever the length (kept
// [B, H, T, T] weights were 0.6 GB at prompts of 756 tokens, and peak RSS grew faster from epoch to
// epoch with them), for one more product per tile.
#pragma once

#include <cstdint>
#include <vector>

namespace navidrive::driver {

struct TrainAttentionShape {
  int64_t B = 0, T = 0, D = 0, H = 0;
  float scale = 1.0f;              // the scores' factor, 1 / sqrt(hd)
  std::vector<int64_t> pad;        // [B], 0 <= pad[b] <= T
  // [B] or empty: row b's queries are its real positions first[b] .. (counted from its first real
  // position), the others get zero output and no gradient from dy; empty: every real position.
  // (The model's last block needs only the positions that predict a target.)
  std::vector<int64_t> first;
  int threads = 1;                 // the products' threads
  int64_t hd() const { return D / H; }
};

// y = softmax(scale q k^T, causal) v per head (pad rows and rows before `first` zeroed). False
// where a product failed (oneDNN missing).
bool CausalAttentionForward(const TrainAttentionShape& s, const float* qkv, float* y);

// dqkv [B, T, 3 D] (overwritten; pad rows zero) from dy (its rows before `first` unread) and the
// forward's qkv.
bool CausalAttentionBackward(const TrainAttentionShape& s, const float* qkv, const float* dy, float* dqkv);

}  // namespace navidrive::driver
