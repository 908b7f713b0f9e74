// The DDS subcommands of navsafe-eval (built when the DDS client library is):
//   live       evaluate whatever runs on the servers, with the live page;
//   benchmark  evaluate one planner over a fixed seeded episode set
//              (docs/evaluation.md), optionally starting the server and the
//              planner as child processes.
// `stop` is set by the signal handler of main().
#pragma once

#include <CLI/CLI.hpp>
#include <atomic>
#include <memory>

namespace navsafe {
namespace eval {

// The two subcommands on navsafe-eval's command line (CLI11): construct
// before parsing, Run after. Not thread-safe.
class DdsCommands {
 public:
  struct Args;
  explicit DdsCommands(CLI::App* app);  // adds `live` and `benchmark` to `app`
  ~DdsCommands();
  // Runs the one given on the command line; 2 when neither was.
  int Run(std::atomic<bool>* stop);

 private:
  std::unique_ptr<Args> a_;
  CLI::App* live_ = nullptr;
  CLI::App* bench_ = nullptr;
};

}  // namespace eval
}  // namespace navsafe
