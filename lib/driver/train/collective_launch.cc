#include "driver/train/collective_launch.h"

#include <charconv>
#include <cstdlib>
#include <optional>

namespace navidrive::driver {

namespace {

// An integer variable; unset: nullopt; set but not an integer: an error naming it.
Result<std::optional<int>> IntVariable(const EnvLookup& env, const char* name) {
  const char* v = env(name);
  if (v == nullptr) return std::optional<int>();
  const std::string_view s(v);
  int value = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (s.empty() || ec != std::errc() || end != s.data() + s.size()) {
    return Status::InvalidArgument("{}='{}' is not an integer", name, s);
  }
  return std::optional<int>(value);
}

Status ReadPort(const EnvLookup& env, int fallback, DistributedOptions* d) {
  NAVI_ASSIGN_OR_RETURN(const std::optional<int> port, IntVariable(env, "MASTER_PORT"));
  d->master_port = port.value_or(fallback);
  return Status::Ok();
}

Result<DistributedOptions> FromTorchrun(const EnvLookup& env) {
  DistributedOptions d;
  d.launcher = "torchrun";
  NAVI_ASSIGN_OR_RETURN(const std::optional<int> world, IntVariable(env, "WORLD_SIZE"));
  NAVI_ASSIGN_OR_RETURN(const std::optional<int> rank, IntVariable(env, "RANK"));
  NAVI_ASSIGN_OR_RETURN(const std::optional<int> local, IntVariable(env, "LOCAL_RANK"));
  if (!world) return Status::InvalidArgument("RANK is set but WORLD_SIZE is not: set both (or neither for one process)");
  d.world_size = *world;
  if (!rank && d.world_size > 1) {
    return Status::InvalidArgument("WORLD_SIZE={} but RANK is not set: each process needs its RANK", d.world_size);
  }
  d.rank = rank.value_or(0);
  d.local_rank = local.value_or(0);
  if (const char* addr = env("MASTER_ADDR")) d.master_addr = addr;
  NAVI_RETURN_IF_ERROR(ReadPort(env, kDefaultMasterPort, &d));
  return d;
}

Result<DistributedOptions> FromSrun(const EnvLookup& env) {
  DistributedOptions d;
  d.launcher = "srun";
  NAVI_ASSIGN_OR_RETURN(const std::optional<int> rank, IntVariable(env, "SLURM_PROCID"));
  NAVI_ASSIGN_OR_RETURN(const std::optional<int> world, IntVariable(env, "SLURM_NTASKS"));
  NAVI_ASSIGN_OR_RETURN(const std::optional<int> local, IntVariable(env, "SLURM_LOCALID"));
  NAVI_ASSIGN_OR_RETURN(const std::optional<int> job, IntVariable(env, "SLURM_JOB_ID"));
  d.rank = rank.value_or(0);
  d.world_size = world.value_or(1);
  d.local_rank = local.value_or(0);
  if (const char* addr = env("MASTER_ADDR")) {
    d.master_addr = addr;
  } else if (d.world_size > 1) {
    // rank 0 of a step runs on the first node of the step (the job's, when the step spans it)
    const char* var = env("SLURM_STEP_NODELIST") != nullptr ? "SLURM_STEP_NODELIST" : "SLURM_JOB_NODELIST";
    const char* list = env(var);
    if (list == nullptr) {
      return Status::InvalidArgument("SLURM_NTASKS={} but neither MASTER_ADDR nor SLURM_JOB_NODELIST is set",
                                     d.world_size);
    }
    auto host = FirstHostOfNodelist(list);
    if (!host.ok()) return host.status().WithContext(var);
    d.master_addr = *host;
  }
  NAVI_RETURN_IF_ERROR(ReadPort(env, kDefaultMasterPort + (job ? *job % 1000 : 0), &d));
  return d;
}

}  // namespace

EnvLookup ProcessEnvironment() {
  return [](const char* name) { return std::getenv(name); };
}

Result<std::string> FirstHostOfNodelist(std::string_view nodelist) {
  std::string host;
  bool in_bracket = false, skipping = false;  // skipping: past the first item of a bracket
  for (const char c : nodelist) {
    if (!in_bracket && c == ',') break;
    if (c == '[') {
      if (in_bracket) return Status::InvalidArgument("'{}': nested '[' in a node list", nodelist);
      in_bracket = true, skipping = false;
    } else if (c == ']') {
      if (!in_bracket) return Status::InvalidArgument("'{}': ']' without '['", nodelist);
      in_bracket = false;
    } else if (in_bracket && (c == ',' || c == '-')) {
      skipping = true;
    } else if (!in_bracket || !skipping) {
      host += c;
    }
  }
  if (in_bracket) return Status::InvalidArgument("'{}': '[' without ']'", nodelist);
  if (host.empty()) return Status::InvalidArgument("'{}': no host in the node list", nodelist);
  return host;
}

Result<DistributedOptions> DistributedFromEnvironment(const EnvLookup& env) {
  Result<DistributedOptions> d = DistributedOptions();
  if (env("WORLD_SIZE") != nullptr || env("RANK") != nullptr) {
    d = FromTorchrun(env);
  } else if (env("SLURM_PROCID") != nullptr && env("SLURM_STEP_ID") != nullptr) {
    // only inside an srun step: a batch script's own shell is not one of the tasks
    d = FromSrun(env);
  }
  if (!d.ok()) return d;
  NAVI_RETURN_IF_ERROR(d->Check());
  return d;
}

}  // namespace navidrive::driver
