#include "driver/kernels/cpu_gemm.h"

#include <dlfcn.h>

#include <immintrin.h>

#include <cstring>

namespace navidrive::driver {

namespace {

// oneDNN's C API (dnnl.h, row-major): dnnl_status_t dnnl_sgemm(transa, transb, M, N, K, alpha,
// A, lda, B, ldb, beta, C, ldc); 0 is dnnl_success.
using Sgemm = int (*)(char, char, int64_t, int64_t, int64_t, float, const float*, int64_t, const float*, int64_t, float,
                      float*, int64_t);
using SetThreads = void (*)(int);
// dnnl_gemm_bf16bf16f32: the same with bfloat16 A and B (dnnl_bfloat16_t, 16 bits).
using GemmBf16Fn = int (*)(char, char, int64_t, int64_t, int64_t, float, const uint16_t*, int64_t, const uint16_t*,
                           int64_t, float, float*, int64_t);

Sgemm LookUpSgemm() {
  static const Sgemm f = reinterpret_cast<Sgemm>(dlsym(RTLD_DEFAULT, "dnnl_sgemm"));
  return f;
}

GemmBf16Fn LookUpGemmBf16() {
  static const GemmBf16Fn f = reinterpret_cast<GemmBf16Fn>(dlsym(RTLD_DEFAULT, "dnnl_gemm_bf16bf16f32"));
  return f;
}

// oneDNN sizes its OpenMP team by the calling thread's setting, which a thread torch did not
// start has at the machine's core count.
void ThreadsHere(int threads) {
  static const SetThreads set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "omp_set_num_threads"));
  thread_local int current = 0;
  if (set != nullptr && threads != current) set(threads);
  current = threads;
}

char Op(bool trans) { return trans ? 'T' : 'N'; }

// g by oneDNN's `gemm` of its type (nullptr: not there), on g.threads threads.
template <typename Fn, typename T>
bool Run(Fn gemm, const GemmOf<T>& g) {
  if (gemm == nullptr) return false;
  ThreadsHere(g.threads < 1 ? 1 : g.threads);
  return gemm(Op(g.trans_a), Op(g.trans_b), g.M, g.N, g.K, g.alpha, g.A, g.lda, g.B, g.ldb, g.beta, g.C, g.ldc) == 0;
}

}  // namespace

bool HaveCpuGemm() { return LookUpSgemm() != nullptr; }

bool CpuGemmNT(int64_t M, int64_t N, int64_t K, const float* A, const float* B, float beta, float* C) {
  const Sgemm sgemm = LookUpSgemm();
  if (sgemm == nullptr) return false;
  ThreadsHere(1);
  return sgemm('N', 'T', M, N, K, 1.0f, A, K, B, K, beta, C, N) == 0;
}

bool CpuGemm(const Gemm& g) { return Run(LookUpSgemm(), g); }

bool HaveCpuGemmBf16() { return LookUpGemmBf16() != nullptr; }

bool CpuHasNativeBf16() {
  static const bool yes = __builtin_cpu_supports("avx512bf16");
  return yes;
}

namespace {

void ToBf16Scalar(const float* x, int64_t n, uint16_t* out) {
  for (int64_t i = 0; i < n; ++i) {
    uint32_t u;
    std::memcpy(&u, x + i, sizeof u);
    const bool nan = (u & 0x7fffffffu) > 0x7f800000u;
    const bool subnormal = (u & 0x7f800000u) == 0;
    // add half an ulp of the kept bits, rounding a tie to the even one
    const uint32_t rounded = u + 0x7fffu + ((u >> 16) & 1u);
    out[i] = static_cast<uint16_t>(nan ? (u >> 16) | 0x40u : subnormal ? (u >> 16) & 0x8000u : rounded >> 16);
  }
}

// 16 at a time by the CPU's own conversion (the same rounding, subnormals to zero, quiet NaN),
// the rest as above.
__attribute__((target("avx512f,avx512bf16"))) void ToBf16Avx512(const float* x, int64_t n, uint16_t* out) {
  int64_t i = 0;
  for (; i + 16 <= n; i += 16) {
    const __m256bh v = _mm512_cvtneps_pbh(_mm512_loadu_ps(x + i));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + i), reinterpret_cast<const __m256i&>(v));
  }
  ToBf16Scalar(x + i, n - i, out + i);
}

}  // namespace

void ToBf16(const float* x, int64_t n, uint16_t* out) {
  if (CpuHasNativeBf16()) {
    ToBf16Avx512(x, n, out);
  } else {
    ToBf16Scalar(x, n, out);
  }
}

bool CpuGemmBf16(const GemmBf16& g) { return Run(LookUpGemmBf16(), g); }

}  // namespace navidrive::driver
