// The navsafe-agent commands that need the DDS service or the learn/act
// split; linked into navsafe-agent when it is built with navsafe::agent_dds
// (NAVSAFE_AGENT_WITH_DDS). Each *Main takes the whole argv (argv[1] is the
// command) and returns the exit status: 0 ok, 1 error, 2 bad command line.
//
//   navsafe-agent train --backend dds ...   (agent_main's train + the flags below)
//   navsafe-agent run --backend dds --checkpoint CKPT [--deterministic|--stochastic]
//                     [--episodes N] [--reset] [--takeover] [--seed S] [--threads 1|2]
//                     [--idle-timeout S] [--quiet] [DDS flags]
//   navsafe-agent learn --env PROFILE --variant V [--agent CFG] --out DIR [--total-steps N]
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

#include "navsafe/agent/dds_backend.h"
#include "navsafe/common/status.h"

namespace navsafe {
namespace agent {
namespace cli {

// Usage lines of the commands above (appended to navsafe-agent's usage).
extern const char* const kDdsUsage;

// Valued flags `train` accepts for --backend dds (and --backend itself).
const std::vector<std::string>& TrainDdsFlags();
// DdsBackendOptions from parsed flags (flag → value); errors name the flag.
Status DdsBackendOptionsFromFlags(const std::map<std::string, std::string>& kv,
                                  DdsBackendOptions* out);
// True when argv holds "--backend dds".
bool WantsDdsBackend(int argc, char** argv);

int RunDdsMain(int argc, char** argv, const std::atomic<bool>* stop);
int LearnMain(int argc, char** argv, const std::atomic<bool>* stop);
int ActMain(int argc, char** argv, const std::atomic<bool>* stop);
int EnvConfigMain(int argc, char** argv);

}  // namespace cli
}  // namespace agent
}  // namespace navsafe
