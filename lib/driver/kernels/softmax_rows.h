// Internal to lib/driver (torch-free): the softmax of the shared-prefix decoder's attention rows
// (shared_step.h), over host memory: one pass for the row's maximum, one for the exponentials and
// their sum, one to divide by it. The exponentials are SLEEF's (the vector math library that
// torch's own softmax calls), 16 or 8 floats at a time where the CPU has AVX-512 or AVX2 with
// FMA, std::exp otherwise; the results differ between the three in their last bits (the order of
// the sum).
#pragma once

#include <cstdint>

namespace navidrive::driver {

// rows[n, 0 .. W) replaced by its softmax, for rows [n0, n1) (W floats apart). A row's entries
// are finite (the decoder masks with -1e9, not -inf), so a row that is all mask comes out uniform,
// as torch's.
void SoftmaxRows(float* rows, int64_t W, int64_t n0, int64_t n1);

// The three ways, for the tests: SoftmaxRows takes the first this CPU runs.
enum class SoftmaxIsa { kAvx512, kAvx2, kScalar };
bool CpuRuns(SoftmaxIsa isa);
void SoftmaxRowsOn(SoftmaxIsa isa, float* rows, int64_t W, int64_t n0, int64_t n1);

}  // namespace navidrive::driver
