// Internal to lib/driver (torch-free header): the ranks of a data-parallel run, connected over
// c10d — a TCPStore on rank 0 (MASTER_ADDR:MASTER_PORT) for the rendezvous and the agreement
// checks, and a process group for the tensors (Gloo; NCCL for CUDA tensors where libtorch has
// it). With world size 1 nothing is connected and every operation returns at once, so a single
// process runs exactly the code it ran before data parallelism existed.
// The tensor operations are in collective_ops.h.
#pragma once

#include <memory>
#include <string>

#include "driver/train/collective_launch.h"
#include "driver/options.h"
#include "util/status.h"

namespace navidrive::driver {

class Collective {
 public:
  // Connects this rank to the others (waiting up to d.timeout_s for them); errors name the
  // variable to fix (a port in use, an unreachable MASTER_ADDR).
  static Result<std::unique_ptr<Collective>> Connect(const DistributedOptions& d, Device device);
  ~Collective();
  Collective(const Collective&) = delete;
  Collective& operator=(const Collective&) = delete;

  int rank() const { return d_.rank; }
  int world_size() const { return d_.world_size; }
  bool root() const { return d_.rank == 0; }
  bool enabled() const { return d_.enabled(); }
  const DistributedOptions& options() const { return d_; }

  // Every rank's `value` of `what` must be rank 0's; a rank that differs fails there and on
  // rank 0, naming the rank (the flags, or the data read, differ between the launches).
  Status Agree(const std::string& what, const std::string& value);

  struct Impl;  // the store and the process group (collective.cc)
  Impl* impl() const { return impl_.get(); }

 private:
  explicit Collective(DistributedOptions d);
  DistributedOptions d_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace navidrive::driver
