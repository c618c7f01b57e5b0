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

}  // namespace navidrive::driver
