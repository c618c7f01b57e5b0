// The launch of a data-parallel run read from the environment (driver/distributed.h): torchrun's
// and srun's variables, the first host of a Slurm node list, and the errors naming the variable.
#include <map>
#include <string>

#include <gtest/gtest.h>

#include "driver/train/collective_launch.h"

namespace navidrive::driver {
namespace {

Result<DistributedOptions> FromEnv(const std::map<std::string, std::string>& vars) {
  return DistributedFromEnvironment([&vars](const char* name) -> const char* {
    const auto it = vars.find(name);
    return it == vars.end() ? nullptr : it->second.c_str();
  });
}

std::string ErrorOf(const std::map<std::string, std::string>& vars) {
  const auto d = FromEnv(vars);
  EXPECT_FALSE(d.ok());
  EXPECT_EQ(d.status().code(), StatusCode::kInvalidArgument);
  return d.ok() ? "" : d.status().message();
}

TEST(Distributed, FirstHostOfNodelist) {
  EXPECT_EQ(*FirstHostOfNodelist("node07"), "node07");
  EXPECT_EQ(*FirstHostOfNodelist("a,b"), "a");
  EXPECT_EQ(*FirstHostOfNodelist("node[01-04]"), "node01");
  EXPECT_EQ(*FirstHostOfNodelist("node[09,01-04],gpu1"), "node09");
  EXPECT_EQ(*FirstHostOfNodelist("gpu-a[3-4],gpu-b[1-2]"), "gpu-a3");
  EXPECT_EQ(*FirstHostOfNodelist("rack[1-2]-n[3-4]"), "rack1-n3");
  EXPECT_FALSE(FirstHostOfNodelist("node[01-04").ok());
  EXPECT_FALSE(FirstHostOfNodelist("node01]").ok());
  EXPECT_FALSE(FirstHostOfNodelist("n[[1]]").ok());
  EXPECT_FALSE(FirstHostOfNodelist("").ok());
}

TEST(Distributed, NoLauncherIsOneProcess) {
  const auto d = FromEnv({{"PATH", "/usr/bin"}});
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_FALSE(d->enabled());
  EXPECT_EQ(d->rank, 0);
  EXPECT_EQ(d->world_size, 1);
}

TEST(Distributed, Torchrun) {
  const auto d = FromEnv({{"RANK", "3"}, {"WORLD_SIZE", "4"}, {"LOCAL_RANK", "1"}, {"MASTER_ADDR", "n1"},
                          {"MASTER_PORT", "1234"}});
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_TRUE(d->enabled());
  EXPECT_EQ(d->rank, 3);
  EXPECT_EQ(d->world_size, 4);
  EXPECT_EQ(d->local_rank, 1);
  EXPECT_EQ(d->master_addr, "n1");
  EXPECT_EQ(d->master_port, 1234);
  EXPECT_EQ(d->launcher, "torchrun");
  const auto p = FromEnv({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "n1"}});
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(p->master_port, kDefaultMasterPort);
  // torchrun's variables win over Slurm's (torchrun started inside an srun step)
  const auto t = FromEnv({{"RANK", "1"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "n1"}, {"SLURM_STEP_ID", "0"},
                          {"SLURM_PROCID", "0"}, {"SLURM_NTASKS", "1"}});
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->rank, 1);
  EXPECT_EQ(t->launcher, "torchrun");
}

TEST(Distributed, Srun) {
  const auto d = FromEnv({{"SLURM_STEP_ID", "0"}, {"SLURM_PROCID", "1"}, {"SLURM_NTASKS", "8"}, {"SLURM_LOCALID", "1"},
                          {"SLURM_JOB_ID", "4242"}, {"SLURM_JOB_NODELIST", "gpu[07-08]"}});
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_EQ(d->rank, 1);
  EXPECT_EQ(d->world_size, 8);
  EXPECT_EQ(d->local_rank, 1);
  EXPECT_EQ(d->master_addr, "gpu07");
  EXPECT_EQ(d->master_port, kDefaultMasterPort + 242);  // 29500 + job id mod 1000
  EXPECT_EQ(d->launcher, "srun");
  // the step's node list when the step has one; MASTER_ADDR / MASTER_PORT override
  const auto s = FromEnv({{"SLURM_STEP_ID", "1"}, {"SLURM_PROCID", "0"}, {"SLURM_NTASKS", "2"},
                          {"SLURM_JOB_NODELIST", "n[1-4]"}, {"SLURM_STEP_NODELIST", "n[3-4]"}});
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->master_addr, "n3");
  const auto m = FromEnv({{"SLURM_STEP_ID", "1"}, {"SLURM_PROCID", "0"}, {"SLURM_NTASKS", "2"},
                          {"SLURM_JOB_NODELIST", "n[1-4]"}, {"MASTER_ADDR", "login"}, {"MASTER_PORT", "4000"}});
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->master_addr, "login");
  EXPECT_EQ(m->master_port, 4000);
}

// A batch script's own shell has SLURM_NTASKS and SLURM_PROCID but is no task of a step.
TEST(Distributed, SbatchShellIsOneProcess) {
  const auto d = FromEnv({{"SLURM_PROCID", "0"}, {"SLURM_NTASKS", "4"}, {"SLURM_JOB_NODELIST", "n[1-4]"}});
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_FALSE(d->enabled());
}

TEST(Distributed, BadLaunchesNameTheVariable) {
  EXPECT_NE(ErrorOf({{"RANK", "0"}, {"WORLD_SIZE", "2"}}).find("MASTER_ADDR is not set"), std::string::npos);
  EXPECT_NE(ErrorOf({{"RANK", "2"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "h"}}).find("RANK=2 must be in [0, WORLD_SIZE=2)"),
            std::string::npos);
  EXPECT_NE(ErrorOf({{"RANK", "-1"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "h"}}).find("RANK=-1"), std::string::npos);
  EXPECT_NE(ErrorOf({{"RANK", "0"}}).find("WORLD_SIZE is not"), std::string::npos);
  EXPECT_NE(ErrorOf({{"WORLD_SIZE", "2"}, {"MASTER_ADDR", "h"}}).find("RANK is not set"), std::string::npos);
  EXPECT_NE(ErrorOf({{"RANK", "0"}, {"WORLD_SIZE", "2x"}}).find("WORLD_SIZE='2x' is not an integer"), std::string::npos);
  EXPECT_NE(ErrorOf({{"RANK", "0"}, {"WORLD_SIZE", "0"}}).find("WORLD_SIZE=0 must be >= 1"), std::string::npos);
  EXPECT_NE(ErrorOf({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "h"}, {"MASTER_PORT", "70000"}})
                .find("MASTER_PORT=70000 must be in [1, 65535]"),
            std::string::npos);
  EXPECT_NE(ErrorOf({{"SLURM_STEP_ID", "0"}, {"SLURM_PROCID", "5"}, {"SLURM_NTASKS", "2"}, {"SLURM_JOB_NODELIST", "n1"}})
                .find("SLURM_PROCID=5 must be in [0, SLURM_NTASKS=2)"),
            std::string::npos);
  EXPECT_NE(ErrorOf({{"SLURM_STEP_ID", "0"}, {"SLURM_PROCID", "0"}, {"SLURM_NTASKS", "2"}})
                .find("neither MASTER_ADDR nor SLURM_JOB_NODELIST"),
            std::string::npos);
  EXPECT_NE(ErrorOf({{"SLURM_STEP_ID", "0"}, {"SLURM_PROCID", "0"}, {"SLURM_NTASKS", "2"}, {"SLURM_JOB_NODELIST", "n[1"}})
                .find("SLURM_JOB_NODELIST: 'n[1': '[' without ']'"),
            std::string::npos);
}

TEST(Distributed, TimeoutIsChecked) {
  DistributedOptions d;
  d.timeout_s = 0;
  EXPECT_NE(d.Check().message().find("--dist-timeout"), std::string::npos);
}

}  // namespace
}  // namespace navidrive::driver
