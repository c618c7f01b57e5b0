// Internal to lib/driver: what a run sets up in torch before it starts (torch-free header, so the
// train / predict drivers that call it compile without libtorch).
#pragma once

#include <cstdint>

#include "driver/options.h"
#include "util/status.h"

namespace navidrive::driver {

// Keeps large allocations in the heap (see runtime.cc), checks that `device` is there and sets
// torch's intra-op threads and the BLAS's threads when threads > 0.
Status PrepareRuntime(Device device, int threads);

// The BLAS library's own thread pool (OpenBLAS, when it is the one loaded) to `threads`.
void SetBlasThreads(int threads);

// The allocator setting alone (benchmarks).
void KeepLargeAllocationsInTheHeap();
// Hands the heap's free pages back to the kernel (malloc_trim): called between epochs, so that
// blocks freed in one epoch's pattern of batch shapes do not stay resident into the next.
void ReleaseFreeHeapPages();

// This process's peak resident memory so far (VmHWM of /proc/self/status) in bytes; 0 where the
// kernel does not say.
int64_t PeakResidentBytes();

}  // namespace navidrive::driver
