#include "driver/kernels/softmax_rows.h"

#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <limits>

// sleef.h declares its AVX-512 and AVX2 functions only where the whole file is compiled for them;
// here only the functions below are, so the two that they call are declared as the header does.
extern "C" {
__m512 Sleef_finz_expf16_u10avx512f(__m512);
__m256 Sleef_finz_expf8_u10avx2(__m256);
}

namespace navidrive::driver {

namespace {

constexpr float kLow = -std::numeric_limits<float>::infinity();

// Where a row's tail is shorter than a vector: the tail in a vector's worth of floats padded with
// -inf, whose exponential is 0, so that the tail takes the vector code's path.
template <int kLanes>
struct Tail {
  explicit Tail(const float* x, int64_t n) : n(n) {
    std::fill(v, v + kLanes, kLow);
    std::copy(x, x + n, v);
  }
  void Store(float* x) const { std::copy(v, v + n, x); }
  alignas(64) float v[kLanes];
  int64_t n;
};

// RowsAvx512 and RowsAvx2 are one algorithm in two instruction sets. They stay two functions: a
// template over the vector width would call the intrinsics from a function of no target, which
// GCC 12 refuses ("inlining failed in call to 'always_inline' ...: target specific option
// mismatch").
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"  // GCC 12 on _mm512_reduce_*
__attribute__((target("arch=x86-64-v4"))) void RowsAvx512(float* rows, int64_t W, int64_t n0, int64_t n1) {
  const int64_t whole = W / 16 * 16;
  for (int64_t n = n0; n < n1; ++n) {
    float* x = rows + n * W;
    Tail<16> tail(x + whole, W - whole);
    __m512 m = _mm512_loadu_ps(tail.v);
    for (int64_t j = 0; j < whole; j += 16) m = _mm512_max_ps(m, _mm512_loadu_ps(x + j));
    const __m512 top = _mm512_set1_ps(_mm512_reduce_max_ps(m));
    __m512 sum = _mm512_setzero_ps();
    for (int64_t j = 0; j < whole; j += 16) {
      const __m512 e = Sleef_finz_expf16_u10avx512f(_mm512_sub_ps(_mm512_loadu_ps(x + j), top));
      _mm512_storeu_ps(x + j, e);
      sum = _mm512_add_ps(sum, e);
    }
    const __m512 e = Sleef_finz_expf16_u10avx512f(_mm512_sub_ps(_mm512_load_ps(tail.v), top));
    _mm512_store_ps(tail.v, e);
    sum = _mm512_add_ps(sum, e);
    const __m512 inv = _mm512_set1_ps(1.0f / _mm512_reduce_add_ps(sum));
    for (int64_t j = 0; j < whole; j += 16) _mm512_storeu_ps(x + j, _mm512_mul_ps(_mm512_loadu_ps(x + j), inv));
    _mm512_store_ps(tail.v, _mm512_mul_ps(_mm512_load_ps(tail.v), inv));
    tail.Store(x + whole);
  }
}
#pragma GCC diagnostic pop

__attribute__((target("arch=x86-64-v3"))) float Sum8(__m256 v) {
  const __m128 s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  const __m128 t = _mm_add_ps(s, _mm_movehl_ps(s, s));
  return _mm_cvtss_f32(_mm_add_ss(t, _mm_movehdup_ps(t)));
}

__attribute__((target("arch=x86-64-v3"))) float Max8(__m256 v) {
  const __m128 s = _mm_max_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  const __m128 t = _mm_max_ps(s, _mm_movehl_ps(s, s));
  return _mm_cvtss_f32(_mm_max_ss(t, _mm_movehdup_ps(t)));
}

__attribute__((target("arch=x86-64-v3"))) void RowsAvx2(float* rows, int64_t W, int64_t n0, int64_t n1) {
  const int64_t whole = W / 8 * 8;
  for (int64_t n = n0; n < n1; ++n) {
    float* x = rows + n * W;
    Tail<8> tail(x + whole, W - whole);
    __m256 m = _mm256_loadu_ps(tail.v);
    for (int64_t j = 0; j < whole; j += 8) m = _mm256_max_ps(m, _mm256_loadu_ps(x + j));
    const __m256 top = _mm256_set1_ps(Max8(m));
    __m256 sum = _mm256_setzero_ps();
    for (int64_t j = 0; j < whole; j += 8) {
      const __m256 e = Sleef_finz_expf8_u10avx2(_mm256_sub_ps(_mm256_loadu_ps(x + j), top));
      _mm256_storeu_ps(x + j, e);
      sum = _mm256_add_ps(sum, e);
    }
    const __m256 e = Sleef_finz_expf8_u10avx2(_mm256_sub_ps(_mm256_load_ps(tail.v), top));
    _mm256_store_ps(tail.v, e);
    sum = _mm256_add_ps(sum, e);
    const __m256 inv = _mm256_set1_ps(1.0f / Sum8(sum));
    for (int64_t j = 0; j < whole; j += 8) _mm256_storeu_ps(x + j, _mm256_mul_ps(_mm256_loadu_ps(x + j), inv));
    _mm256_store_ps(tail.v, _mm256_mul_ps(_mm256_load_ps(tail.v), inv));
    tail.Store(x + whole);
  }
}

void RowsScalar(float* rows, int64_t W, int64_t n0, int64_t n1) {
  for (int64_t n = n0; n < n1; ++n) {
    float* x = rows + n * W;
    const float top = *std::max_element(x, x + W);
    float sum = 0;
    for (int64_t j = 0; j < W; ++j) sum += x[j] = std::exp(x[j] - top);
    const float inv = 1.0f / sum;
    for (int64_t j = 0; j < W; ++j) x[j] *= inv;
  }
}

}  // namespace

bool CpuRuns(SoftmaxIsa isa) {
  __builtin_cpu_init();
  switch (isa) {
    case SoftmaxIsa::kAvx512: return __builtin_cpu_supports("x86-64-v4");
    case SoftmaxIsa::kAvx2: return __builtin_cpu_supports("x86-64-v3");
    case SoftmaxIsa::kScalar: return true;
  }
  return false;
}

void SoftmaxRowsOn(SoftmaxIsa isa, float* rows, int64_t W, int64_t n0, int64_t n1) {
  if (W <= 0) return;
  switch (isa) {
    case SoftmaxIsa::kAvx512: return RowsAvx512(rows, W, n0, n1);
    case SoftmaxIsa::kAvx2: return RowsAvx2(rows, W, n0, n1);
    case SoftmaxIsa::kScalar: return RowsScalar(rows, W, n0, n1);
  }
}

void SoftmaxRows(float* rows, int64_t W, int64_t n0, int64_t n1) {
  static const SoftmaxIsa isa = CpuRuns(SoftmaxIsa::kAvx512) ? SoftmaxIsa::kAvx512
                                : CpuRuns(SoftmaxIsa::kAvx2)  ? SoftmaxIsa::kAvx2
                                                              : SoftmaxIsa::kScalar;
  SoftmaxRowsOn(isa, rows, W, n0, n1);
}

}  // namespace navidrive::driver
