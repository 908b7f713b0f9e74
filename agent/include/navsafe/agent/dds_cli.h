// The navsafe-agent commands that need the DDS service or the learn/act
// split; linked into navsafe-agent when it is built with navsafe::agent_dds
// (NAVSAFE_AGENT_WITH_DDS). Each command returns the exit status: 0 ok,
// 1 error, 2 bad command line.
//
//   navsafe-agent train --backend dds ...   (agent_main's train + the flags below)
//   navsafe-agent run --backend dds --checkpoint CKPT [--deterministic|--stochastic]
//                     [--episodes N] [--reset] [--takeover] [--seed S] [--threads 1|2]
//                     [--idle-timeout S] [--quiet] [DDS flags]
//   navsafe-agent learn --env PROFILE --variant V [--agent CFG] --out-dir DIR [--total-steps N]
//                       [--seed S] [--resume CKPT] [--threads 1|2] [--num-envs N]
//                       [--port P] [--port-file F] [--workers W] [--fragments-per-update K]
//                       [--worker-timeout S] [--quiet]
//   navsafe-agent act [--port P | --port-file F] [--backend inprocess|dds] [--threads 1|2]
//                     [--name NAME] [--connect-timeout S] [DDS flags]
//   navsafe-agent env-config --env PROFILE --variant V [--out FILE]
//
// DDS flags: --servers N, --server-ids ID,ID, --domain D, --partition P,
// --transport shm_udp|udp|loopback|discovery, --seeding backend|server,
// --step-timeout S, --discovery-timeout S. Flags override NAVSAFE_DOMAIN_ID,
// NAVSAFE_PARTITION, NAVSAFE_TRANSPORT (and the other NAVSAFE_* variables of
// dds::ApplyEnvironment), which override the defaults; NAVSAFE_SHM=0|1
// sets DdsBackendOptions.shm. The learner's port:
// --port, else NAVSAFE_LEARNER_PORT, else 17017 (127.0.0.1 only).
//
// Thread-safety: call from main() only.
#pragma once

#include <atomic>
#include <map>
#include <string>
#include <vector>

#include "navsafe/agent/cli_flags.h"
#include "navsafe/agent/dds_backend.h"
#include "navsafe/common/status.h"

namespace navsafe {
namespace agent {
namespace cli {

// The DDS flags of train --backend dds, run --backend dds and act.
const std::vector<FlagSpec>& DdsFlagSpecs();
// The flags of run --backend dds (DDS flags included).
const std::vector<FlagSpec>& RunDdsSpecs();
// DdsBackendOptions from parsed flags (flag → value); errors name the flag.
Status DdsBackendOptionsFromFlags(const std::map<std::string, std::string>& kv,
                                  DdsBackendOptions* out);

// run --backend dds, once parsed (`cmd` is the run subcommand).
int RunDdsMain(const CLI::App* cmd, const FlagValues& flags, const std::atomic<bool>* stop);

// learn, act and env-config on navsafe-agent's command line: construct
// before parsing, Run after.
class DdsCommands {
 public:
  explicit DdsCommands(CLI::App* app);
  // Runs the one given; 2 when none of them was.
  int Run(const std::atomic<bool>* stop);

 private:
  CLI::App* learn_ = nullptr;
  CLI::App* act_ = nullptr;
  CLI::App* env_config_ = nullptr;
  FlagValues learn_v_, act_v_, env_config_v_;
};

}  // namespace cli
}  // namespace agent
}  // namespace navsafe
