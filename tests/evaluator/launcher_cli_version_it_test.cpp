// The shared command line of the executables (navsafe/common/cli_app.h), run
// for real: --version names the build, each subcommand's --help lists its
// own flags (not a global usage), old spellings still work, and an error
// says where help is. Each run is bounded by `timeout`.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "eval_test_util.h"
#include "navsafe/evaluator/results_io.h"

namespace navsafe {
namespace eval {
namespace {

struct Outcome {
  int rc = -1;
  std::string out, err;
};

Outcome Exec(const std::string& dir, const std::string& binary, const std::string& args) {
  const std::string out = dir + "/stdout.log", err = dir + "/stderr.log";
  const std::string cmd = "cd " + std::string(NAVSAFE_SOURCE_DIR) + " && timeout 20 " +
                          std::string(NAVSAFE_BINARY_DIR) + "/" + binary + " " + args + " > " +
                          out + " 2> " + err + " < /dev/null";
  const int rc = std::system(cmd.c_str());
  Outcome r;
  r.rc = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  ReadTextFile(out, &r.out);
  ReadTextFile(err, &r.err);
  return r;
}

TEST(CliVersion, EveryExecutableNamesItsBuild) {
  const std::string dir = testutil::MakeTempDir("navsafe_cli_version");
  for (const std::string b :
       {"common/navsafe-sim", "server/navsafe-server", "server/navsafe-example-planner",
        "evaluator/navsafe-eval", "agent/navsafe-agent", "tools/navsafe-bench-policy",
        "server/ros2/navsafe-ros2-bridge"}) {
    SCOPED_TRACE(b);
    const Outcome r = Exec(dir, b, "--version");
    EXPECT_EQ(r.rc, 0) << r.err;
    const std::string name = b.substr(b.find_last_of('/') + 1);
    EXPECT_EQ(r.out.rfind(name + " ", 0), 0u) << r.out;
    for (const char* k : {"(git ", "build: ", "ISA level: -march=", "-ffp-contract=off"}) {
      EXPECT_NE(r.out.find(k), std::string::npos) << k << " in " << r.out;
    }
    EXPECT_EQ(r.err, "");
  }
}

TEST(CliVersion, EachSubcommandHelpListsItsOwnFlags) {
  const std::string dir = testutil::MakeTempDir("navsafe_cli_subhelp");
  struct Case {
    std::string binary, sub;
    std::vector<std::string> has, lacks;
  };
  const std::vector<Case> cases = {
      {"agent/navsafe-agent",
       "train",
       {"--total-steps", "--out-dir", "--resume"},
       {"--checkpoint"}},
      {"agent/navsafe-agent", "run", {"--checkpoint", "--stochastic", "--set"}, {"--total-steps"}},
      {"agent/navsafe-agent", "learn", {"--workers", "--port-file"}, {"--checkpoint"}},
      {"agent/navsafe-agent", "act", {"--connect-timeout", "--host"}, {"--total-steps"}},
      {"agent/navsafe-agent", "env-config", {"--variant", "--out"}, {"--checkpoint"}},
      {"evaluator/navsafe-eval",
       "benchmark",
       {"--schedule", "--server-cmd", "--seed"},
       {"--until-servers-gone"}},
      {"evaluator/navsafe-eval", "live", {"--until-servers-gone", "--persist"}, {"--schedule"}},
      {"evaluator/navsafe-eval", "replay", {"--records", "--bootstrap-means"}, {"--schedule"}},
      {"evaluator/navsafe-eval", "report", {"--training-log", "--tracks"}, {"--records"}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.binary + " " + c.sub);
    const Outcome r = Exec(dir, c.binary, c.sub + " --help");
    EXPECT_EQ(r.rc, 0) << r.err;
    const std::string name = c.binary.substr(c.binary.find('/') + 1);
    EXPECT_NE(r.out.find("usage: " + name + " " + c.sub + " [OPTIONS]"), std::string::npos)
        << r.out;
    for (const std::string& f : c.has) EXPECT_NE(r.out.find(f), std::string::npos) << f;
    for (const std::string& f : c.lacks) EXPECT_EQ(r.out.find(f + " "), std::string::npos) << f;
  }
  // Old spellings are accepted but not shown.
  const Outcome train = Exec(dir, "agent/navsafe-agent", "train --help");
  EXPECT_EQ(train.out.find("--out "), std::string::npos) << train.out;
  const Outcome sim =
      Exec(dir, "common/navsafe-sim", "--config configs/profiles/table1.pbtxt --episodes 1");
  EXPECT_EQ(sim.rc, 0) << sim.err;
  EXPECT_NE(sim.out.find("1 episodes (straight-to-goal planner, profile table1)"),
            std::string::npos)
      << sim.out;
}

TEST(CliVersion, ErrorsSayWhereHelpIs) {
  const std::string dir = testutil::MakeTempDir("navsafe_cli_errhelp");
  Outcome r = Exec(dir, "agent/navsafe-agent", "train --no-such-flag");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--no-such-flag"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("see 'navsafe-agent train --help'"), std::string::npos) << r.err;
  r = Exec(dir, "evaluator/navsafe-eval", "benchmark --set crossed");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--set must be paper, hard, crossing, dense, circle"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("see 'navsafe-eval benchmark --help'"), std::string::npos) << r.err;
  r = Exec(dir, "server/navsafe-server", "");
  EXPECT_EQ(r.rc, 1);  // navsafe-server's code for a bad command line
  EXPECT_NE(r.err.find("--config is required"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
