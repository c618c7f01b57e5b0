// Internal to lib/driver (torch-free): the single-threaded float matrix product of the decode
// step on the CPU. Torch's CPU products go to the system's BLAS (OpenBLAS here, whose kernels
// OPENBLAS_CORETYPE may pin to AVX2); oneDNN's sgemm, in the libdnnl that Debian's libtorch is
// linked with, picks its kernels for the CPU it runs on (AVX-512 here: twice OpenBLAS's AVX2
// rate on the step's 48 x 128 x 384 products). Looked up at run time: without it, callers use
// torch's product.
#pragma once

#include <cstdint>

namespace navidrive::driver {

// Whether the oneDNN product is there.
bool HaveCpuGemm();

// C[M, N] = A[M, K] * B[N, K]^T + beta * C (row-major, contiguous), on the calling thread alone
// (its OpenMP team set to one thread: one decoding lane per core, lanes.h). False when the
// product is not there or failed; C is then unspecified.
bool CpuGemmNT(int64_t M, int64_t N, int64_t K, const float* A, const float* B, float beta, float* C);

// The general product: C[M, N] = alpha * op(A) * op(B) + beta * C, op(X) = X or X^T as trans_X,
// row-major with leading dimensions lda / ldb / ldc (the training step's products on strided
// views: a head's queries inside the fused qkv rows), on `threads` OpenMP threads (the calling
// thread's team, as training's --threads). False as above.
struct Gemm {
  bool trans_a = false, trans_b = false;
  int64_t M = 0, N = 0, K = 0;
  float alpha = 1.0f;
  const float* A = nullptr;
  int64_t lda = 0;
  const float* B = nullptr;
  int64_t ldb = 0;
  float beta = 0.0f;
  float* C = nullptr;
  int64_t ldc = 0;
  int threads = 1;
};
bool CpuGemm(const Gemm& g);

}  // namespace navidrive::driver
