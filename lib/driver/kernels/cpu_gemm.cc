#include "driver/kernels/cpu_gemm.h"

#include <dlfcn.h>

namespace navidrive::driver {

namespace {

// oneDNN's C API (dnnl.h, row-major): dnnl_status_t dnnl_sgemm(transa, transb, M, N, K, alpha,
// A, lda, B, ldb, beta, C, ldc); 0 is dnnl_success.
using Sgemm = int (*)(char, char, int64_t, int64_t, int64_t, float, const float*, int64_t, const float*, int64_t, float,
                      float*, int64_t);
using SetThreads = void (*)(int);

Sgemm LookUpSgemm() {
  static const Sgemm f = reinterpret_cast<Sgemm>(dlsym(RTLD_DEFAULT, "dnnl_sgemm"));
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

}  // namespace

bool HaveCpuGemm() { return LookUpSgemm() != nullptr; }

bool CpuGemmNT(int64_t M, int64_t N, int64_t K, const float* A, const float* B, float beta, float* C) {
  const Sgemm sgemm = LookUpSgemm();
  if (sgemm == nullptr) return false;
  ThreadsHere(1);
  return sgemm('N', 'T', M, N, K, 1.0f, A, K, B, K, beta, C, N) == 0;
}

bool CpuGemm(const Gemm& g) {
  const Sgemm sgemm = LookUpSgemm();
  if (sgemm == nullptr) return false;
  ThreadsHere(g.threads < 1 ? 1 : g.threads);
  return sgemm(Op(g.trans_a), Op(g.trans_b), g.M, g.N, g.K, g.alpha, g.A, g.lda, g.B, g.ldb, g.beta, g.C, g.ldc) == 0;
}

}  // namespace navidrive::driver
