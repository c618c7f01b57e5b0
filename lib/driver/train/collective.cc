// The c10d side of data-parallel training (see train/collective.h).
#include <chrono>
#include <cstdlib>
#include <exception>
#include <string_view>

#include <fmt/format.h>

#include "driver/train/collective_ops.h"

#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#ifdef USE_C10D_NCCL
#include <torch/csrc/distributed/c10d/ProcessGroupNCCL.hpp>
#endif

namespace navidrive::driver {

struct Collective::Impl {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroup> group;
  torch::Device tensor_device = torch::kCPU;  // where the backend wants tensors (NCCL: the GPU)
  double gradient_seconds = 0;
};

namespace {

std::chrono::milliseconds Timeout(const DistributedOptions& d) { return std::chrono::seconds(d.timeout_s); }

std::string Endpoint(const DistributedOptions& d) { return fmt::format("{}:{}", d.master_addr, d.master_port); }

// c10d's messages go on with a stack trace.
std::string FirstLine(const std::exception& e) {
  const std::string what = e.what();
  return what.substr(0, what.find('\n'));
}

// What went wrong in an exchange, and what to look at (Train names this rank).
Status ExchangeFailed(const Collective& ranks, std::string_view what, const std::exception& e) {
  const DistributedOptions& d = ranks.options();
  return Status::IOError(
      "{} failed: a rank of {} exited, or did not get there within --dist-timeout {} s (see the other ranks' logs): {}",
      what, d.world_size, d.timeout_s, FirstLine(e));
}

Result<c10::intrusive_ptr<c10d::Store>> OpenStore(const DistributedOptions& d) {
  c10d::TCPStoreOptions so;
  so.port = static_cast<uint16_t>(d.master_port);
  so.isServer = d.rank == 0;
  so.numWorkers = static_cast<size_t>(d.world_size);
  so.waitWorkers = true;
  so.timeout = Timeout(d);
  try {
    return c10::intrusive_ptr<c10d::Store>(c10::make_intrusive<c10d::TCPStore>(d.master_addr, so));
  } catch (const std::exception& e) {
    const std::string what = FirstLine(e);
    if (what.find("ddress already in use") != std::string::npos) {
      return Status::InvalidArgument("MASTER_PORT={}: rank 0 cannot listen on it, the port is in use on this host "
                                     "(another run?); pick a free one",
                                     d.master_port);
    }
    if (d.rank == 0) {
      return Status::IOError("the rendezvous at {} (MASTER_ADDR:MASTER_PORT) failed: not all {} ranks connected "
                             "within --dist-timeout {} s: {}",
                             Endpoint(d), d.world_size, d.timeout_s, what);
    }
    return Status::IOError("cannot reach rank 0 at {} (MASTER_ADDR:MASTER_PORT) within --dist-timeout {} s: {}",
                           Endpoint(d), d.timeout_s, what);
  }
}

// GLOO_SOCKET_IFNAME picks the interface (as in PyTorch); a loopback master means one host.
std::shared_ptr<::gloo::transport::Device> GlooDevice(const DistributedOptions& d) {
  if (const char* ifname = std::getenv("GLOO_SOCKET_IFNAME"); ifname != nullptr && *ifname != '\0') {
    return c10d::ProcessGroupGloo::createDeviceForInterface(ifname);
  }
  if (d.master_addr == "localhost" || d.master_addr.rfind("127.", 0) == 0) {
    return c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1");
  }
  return c10d::ProcessGroupGloo::createDefaultDevice();
}

// NCCL for CUDA tensors where this libtorch was built with it, Gloo otherwise (Gloo also takes
// CUDA tensors, through host copies).
Status OpenGroup(const DistributedOptions& d, Device device, Collective::Impl* impl) {
#ifdef USE_C10D_NCCL
  if (device == Device::kCuda) {
    auto opts = c10d::ProcessGroupNCCL::Options::create();
    opts->timeout = Timeout(d);
    impl->group = c10::make_intrusive<c10d::ProcessGroupNCCL>(impl->store, d.rank, d.world_size, opts);
    impl->tensor_device = torch::Device(torch::kCUDA, d.local_rank);
    return Status::Ok();
  }
#else
  (void)device;
#endif
  auto opts = c10d::ProcessGroupGloo::Options::create(Timeout(d));
  opts->devices.push_back(GlooDevice(d));
  impl->group = c10::make_intrusive<c10d::ProcessGroupGloo>(impl->store, d.rank, d.world_size, opts);
  return Status::Ok();
}

void Wait(const c10::intrusive_ptr<c10d::Work>& work) { work->wait(); }

}  // namespace

Collective::Collective(DistributedOptions d) : d_(std::move(d)) {}
Collective::~Collective() = default;

Result<std::unique_ptr<Collective>> Collective::Connect(const DistributedOptions& d, Device device) {
  NAVI_RETURN_IF_ERROR(d.Check());
  std::unique_ptr<Collective> ranks(new Collective(d));
  if (!d.enabled()) return ranks;
  ranks->impl_ = std::make_unique<Impl>();
  NAVI_ASSIGN_OR_RETURN(ranks->impl_->store, OpenStore(d));
  try {
    NAVI_RETURN_IF_ERROR(OpenGroup(d, device, ranks->impl_.get()));
  } catch (const std::exception& e) {
    return ExchangeFailed(*ranks, "connecting the process group", e);
  }
  return ranks;
}

Status Collective::Agree(const std::string& what, const std::string& value) {
  if (!enabled()) return Status::Ok();
  const auto key = [&](int r) { return fmt::format("agree/{}/{}", what, r); };
  try {
    impl_->store->set(key(rank()), std::vector<uint8_t>(value.begin(), value.end()));
    for (int r = root() ? 1 : 0; r < (root() ? world_size() : 1); ++r) {
      const std::vector<uint8_t> other = impl_->store->get(key(r));
      if (std::string(other.begin(), other.end()) == value) continue;
      const int differs = root() ? r : rank();
      return Status::InvalidArgument(
          "rank {}'s {} differs from rank 0's ({} != {}): launch every rank with the same flags and inputs", differs,
          what, root() ? std::string(other.begin(), other.end()) : value,
          root() ? value : std::string(other.begin(), other.end()));
    }
  } catch (const std::exception& e) {
    return ExchangeFailed(*this, fmt::format("comparing the {} across ranks", what), e);
  }
  return Status::Ok();
}

Status SumOverRanks(Collective& ranks, torch::Tensor& values) {
  if (!ranks.enabled()) return Status::Ok();
  Collective::Impl* impl = ranks.impl();
  try {
    std::vector<torch::Tensor> t = {values.to(impl->tensor_device).contiguous()};
    Wait(impl->group->allreduce(t));
    values.copy_(t[0]);
  } catch (const std::exception& e) {
    return ExchangeFailed(ranks, "summing over the ranks", e);
  }
  return Status::Ok();
}

Status BroadcastModule(Collective& ranks, torch::nn::Module& module) {
  if (!ranks.enabled()) return Status::Ok();
  torch::NoGradGuard g;
  std::vector<torch::Tensor> tensors = module.parameters();
  for (const torch::Tensor& b : module.buffers()) tensors.push_back(b);
  try {
    for (torch::Tensor& t : tensors) {
      std::vector<torch::Tensor> one = {t};
      Wait(ranks.impl()->group->broadcast(one));
    }
  } catch (const std::exception& e) {
    return ExchangeFailed(ranks, "broadcasting rank 0's parameters", e);
  }
  return Status::Ok();
}

namespace {

// A parameter one rank's rows never reached has no gradient there: it gets zeros where another
// rank has one, so all ranks sum the same buckets; where none has one it stays undefined, as it
// would in one process (the optimizer skips it).
Status AgreeOnDefinedGradients(Collective& ranks, const std::vector<torch::Tensor>& params,
                               std::vector<torch::Tensor>* grads) {
  auto defined = torch::zeros({static_cast<int64_t>(params.size())}, torch::kFloat32);
  for (size_t i = 0; i < params.size(); ++i) defined[static_cast<int64_t>(i)] = params[i].grad().defined() ? 1 : 0;
  NAVI_RETURN_IF_ERROR(SumOverRanks(ranks, defined));
  const float* n = defined.data_ptr<float>();
  for (size_t i = 0; i < params.size(); ++i) {
    if (n[i] == 0) continue;
    torch::Tensor p = params[i];
    if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
    grads->push_back(p.grad());
  }
  return Status::Ok();
}

struct Bucket {
  std::vector<torch::Tensor> grads;
  int64_t bytes = 0;
  std::vector<torch::Tensor> flat;  // one flattened buffer
  c10::intrusive_ptr<c10d::Work> work;
};

std::vector<Bucket> Buckets(const std::vector<torch::Tensor>& grads, int64_t bucket_bytes) {
  std::vector<Bucket> buckets;
  for (const torch::Tensor& g : grads) {
    if (buckets.empty() || buckets.back().bytes >= bucket_bytes ||
        buckets.back().grads.front().scalar_type() != g.scalar_type()) {
      buckets.emplace_back();
    }
    buckets.back().grads.push_back(g);
    buckets.back().bytes += static_cast<int64_t>(g.numel() * g.element_size());
  }
  return buckets;
}

}  // namespace

Status SumGradients(Collective& ranks, const std::vector<torch::Tensor>& params, int64_t bucket_bytes) {
  if (!ranks.enabled()) return Status::Ok();
  const auto t0 = std::chrono::steady_clock::now();
  torch::NoGradGuard g;
  std::vector<torch::Tensor> grads;
  NAVI_RETURN_IF_ERROR(AgreeOnDefinedGradients(ranks, params, &grads));
  std::vector<Bucket> buckets = Buckets(grads, bucket_bytes);
  try {
    // all buckets in flight before the first wait: flattening the next overlaps the sums
    for (Bucket& b : buckets) {
      std::vector<torch::Tensor> views;
      for (const torch::Tensor& t : b.grads) views.push_back(t.reshape({-1}));
      b.flat = {torch::cat(views)};
      b.work = ranks.impl()->group->allreduce(b.flat);
    }
    for (Bucket& b : buckets) {
      Wait(b.work);
      int64_t offset = 0;
      for (torch::Tensor& t : b.grads) {
        t.copy_(b.flat[0].slice(0, offset, offset + t.numel()).view_as(t));
        offset += t.numel();
      }
    }
  } catch (const std::exception& e) {
    return ExchangeFailed(ranks, "summing the gradients", e);
  }
  ranks.impl()->gradient_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return Status::Ok();
}

double GradientSumSeconds(const Collective& ranks) { return ranks.enabled() ? ranks.impl()->gradient_seconds : 0; }

}  // namespace navidrive::driver
