#include "driver/model/runtime.h"

#include <dlfcn.h>
#include <malloc.h>

#include <cstdlib>
#include <fstream>
#include <string>

#include "driver/model/batch.h"

namespace navidrive::driver {

// Torch allocates and frees activation-sized blocks at every step; glibc returns blocks above
// its mmap threshold to the kernel at once, so every step paid page faults on fresh pages (a
// fifth of training time was system time). Keep them in the heap for reuse instead.
void KeepLargeAllocationsInTheHeap() {
  static const bool once = [] {
    mallopt(M_MMAP_THRESHOLD, 512 << 20);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    return true;
  }();
  (void)once;
}

void ReleaseFreeHeapPages() { malloc_trim(0); }

int64_t PeakResidentBytes() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::atoll(line.c_str() + 6) * 1024;  // "VmHWM:   123456 kB"
  }
  return 0;
}

// OpenBLAS keeps its own thread pool, sized to the machine whatever torch's thread count: with
// --threads 1 every small matrix product of a decode step was still handed to a second thread
// and waited for (predict at --samples 96 ran 2x slower on a loaded 2-core machine, with the
// same bytes out). Size it like torch's; looked up at run time, since the BLAS is whichever
// libblas.so.3 the system selects and may not be OpenBLAS.
void SetBlasThreads(int threads) {
  using SetThreads = void (*)(int);
  if (auto* set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) set(threads);
}

torch::Device TorchDevice(Device device) { return device == Device::kCuda ? torch::kCUDA : torch::kCPU; }

Status PrepareRuntime(Device device, int threads) {
  KeepLargeAllocationsInTheHeap();
  if (device == Device::kCuda && !torch::cuda::is_available()) {
    return Status::InvalidArgument("--device cuda: this libtorch build sees no CUDA device");
  }
  if (threads > 0) {
    torch::set_num_threads(threads);
    SetBlasThreads(threads);
  }
  return Status::Ok();
}

}  // namespace navidrive::driver
