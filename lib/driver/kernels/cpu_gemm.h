// Internal to lib/driver (torch-free): the matrix products of the decode step and of the
// training step on the CPU, float and bfloat16. Torch's CPU products go to the system's BLAS
// (OpenBLAS here, whose kernels OPENBLAS_CORETYPE may pin to AVX2); oneDNN's sgemm, in the libdnnl
// that Debian's libtorch is linked with, picks its kernels for the CPU it runs on (AVX-512 here:
// twice OpenBLAS's AVX2 rate on the step's 48 x 128 x 384 products). Looked up at run time:
// without it, callers use torch's product.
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
template <typename T>
struct GemmOf {
  bool trans_a = false, trans_b = false;
  int64_t M = 0, N = 0, K = 0;
  float alpha = 1.0f;
  const T* A = nullptr;
  int64_t lda = 0;
  const T* B = nullptr;
  int64_t ldb = 0;
  float beta = 0.0f;
  float* C = nullptr;
  int64_t ldc = 0;
  int threads = 1;
};
using Gemm = GemmOf<float>;
bool CpuGemm(const Gemm& g);

// The training step's bfloat16 products: oneDNN's gemm_bf16bf16f32 (bfloat16 inputs, float
// accumulation and output, looked up like the sgemm) runs at about twice the float rate on a CPU
// with AVX-512 BF16 (this machine's: 420 against 206 GFLOP/s at 2048^3), which multiplies
// bfloat16 pairs natively. Whether that product is there, and whether the CPU has AVX-512 BF16
// (train --precision auto takes bf16 only then).
bool HaveCpuGemmBf16();
bool CpuHasNativeBf16();

// out[i] = x[i] rounded to bfloat16 (to nearest, ties to even; NaN stays NaN; a subnormal
// becomes a zero of its sign, as AVX-512 BF16's conversion makes it), as its 16 bits.
void ToBf16(const float* x, int64_t n, uint16_t* out);

// C[M, N] = alpha * op(A) * op(B) + beta * C over bfloat16 A and B (their bits), float C,
// row-major with leading dimensions, on `threads` OpenMP threads. False when the product is not
// there or failed.
using GemmBf16 = GemmOf<uint16_t>;  // A and B as bfloat16 bits
bool CpuGemmBf16(const GemmBf16& g);

}  // namespace navidrive::driver
