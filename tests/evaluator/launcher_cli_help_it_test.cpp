// Every user-facing executable follows one command-line convention
// (navsafe/common/cli.h): -h or --help, anywhere, prints the usage to
// stdout and exits 0; an unknown argument prints an error and the usage to
// stderr and exits non-zero (2; navsafe-server documents 1 for a bad command
// line), having started nothing. Each run is bounded by
// `timeout`.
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
  const std::string cmd = "timeout 20 " + std::string(NAVSAFE_BINARY_DIR) + "/" + binary + " " +
                          args + " > " + out + " 2> " + err + " < /dev/null";
  const int rc = std::system(cmd.c_str());
  Outcome r;
  r.rc = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  ReadTextFile(out, &r.out);
  ReadTextFile(err, &r.err);
  return r;
}

// The executable and a command line that leads up to where a help flag or a
// bad argument goes (a subcommand, where the tool has them).
struct Tool {
  std::string binary, prefix;
};

const std::vector<Tool>& Tools() {
  static const std::vector<Tool> tools = {
      {"tools/navsafe", "demo"},
      {"tools/navsafe", "eval"},
      {"tools/navsafe-bench-policy", ""},
      {"agent/navsafe-agent", "train"},
      {"agent/navsafe-agent", "run"},
      {"common/navsafe-sim", ""},
      {"server/navsafe-server", ""},
      {"server/navsafe-example-planner", ""},
      {"evaluator/navsafe-eval", "replay"},
      {"evaluator/navsafe-eval", "report"},
      {"evaluator/navsafe-eval", "live"},
      {"evaluator/navsafe-eval", "benchmark"},
  };
  return tools;
}

TEST(CliHelp, HelpGoesToStdoutAndExitsZero) {
  const std::string dir = testutil::MakeTempDir("navsafe_cli_help");
  for (const Tool& t : Tools()) {
    for (const char* flag : {"--help", "-h"}) {
      SCOPED_TRACE(t.binary + " " + t.prefix + " " + flag);
      const Outcome r = Exec(dir, t.binary, t.prefix + " " + flag);
      EXPECT_EQ(r.rc, 0) << r.err;
      EXPECT_NE(r.out.find("usage"), std::string::npos) << r.out;
      EXPECT_EQ(r.err, "");
    }
  }
  // Anywhere on the line, after other arguments too.
  const Outcome r = Exec(dir, "agent/navsafe-agent", "run --episodes 3 --help");
  EXPECT_EQ(r.rc, 0);
  EXPECT_NE(r.out.find("navsafe-agent run"), std::string::npos);
}

TEST(CliHelp, AnUnknownArgumentIsAnErrorWithTheUsageOnStderr) {
  const std::string dir = testutil::MakeTempDir("navsafe_cli_bad");
  for (const Tool& t : Tools()) {
    SCOPED_TRACE(t.binary + " " + t.prefix);
    const Outcome r = Exec(dir, t.binary, t.prefix + " --no-such-flag 1");
    EXPECT_EQ(r.rc, t.binary == "server/navsafe-server" ? 1 : 2) << r.err;
    EXPECT_NE(r.err.find("usage"), std::string::npos) << r.err;
    EXPECT_EQ(r.out.find("usage"), std::string::npos) << r.out;
  }
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
