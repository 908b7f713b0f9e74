// The DDS subcommands of navsafe-eval (built when the DDS client library is):
//   live       evaluate whatever runs on the servers, with the live page;
//   benchmark  evaluate one planner over a fixed seeded episode set
//              (docs/evaluation.md), optionally starting the server and the
//              planner as child processes.
// `stop` is set by the signal handler of main().
#pragma once

#include <atomic>

namespace navsafe {
namespace eval {

int CmdLive(int argc, char** argv, std::atomic<bool>* stop);
int CmdBenchmark(int argc, char** argv, std::atomic<bool>* stop);

}  // namespace eval
}  // namespace navsafe
