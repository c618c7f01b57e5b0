// Data-parallel training's launch: which rank this process is, how many there are and where
// they meet, read from the launcher's environment (torch-free, so the tool and tests include it).
//
// torchrun (or any launcher that follows its convention): RANK, WORLD_SIZE, MASTER_ADDR,
// MASTER_PORT, LOCAL_RANK. Slurm, inside an `srun` step: SLURM_PROCID, SLURM_NTASKS,
// SLURM_LOCALID, and the first host of SLURM_JOB_NODELIST as the master unless MASTER_ADDR is
// set. MASTER_PORT defaults to 29500 (torchrun's default); under srun to 29500 + SLURM_JOB_ID
// mod 1000, so two jobs that share a node do not meet on one port. Neither: one process.
#pragma once

#include <functional>
#include <string>
#include <string_view>

#include "driver/options.h"
#include "util/status.h"

namespace navidrive::driver {

// Looks a variable up: nullptr when unset. The default reads the process environment.
using EnvLookup = std::function<const char*(const char*)>;
EnvLookup ProcessEnvironment();

// The launch this process is part of; errors name the variable that is wrong.
Result<DistributedOptions> DistributedFromEnvironment(const EnvLookup& env = ProcessEnvironment());

// The first host of a Slurm node list: "node07", "a,b" -> a, "node[01-04,09],gpu1" -> node01,
// "rack[1-2]-n[3-4]" -> rack1-n3.
Result<std::string> FirstHostOfNodelist(std::string_view nodelist);

}  // namespace navidrive::driver
