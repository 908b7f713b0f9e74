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

// A number that is not one, or out of range, is refused by name (never
// read as 0 or wrapped); a directory or a device given as an input file is
// refused by name (never read as empty, or forever).
TEST(CliHelp, MalformedNumbersAndNonFilesAreRefusedByName) {
  const std::string dir = testutil::MakeTempDir("navsafe_cli_numbers");
  const std::string ckpt = testutil::SourcePath("policies/table1/dz.ckpt");
  struct Case {
    std::string binary, args, expect;
  };
  const std::vector<Case> cases = {
      {"common/navsafe-sim", "--episodes abc", "--episodes 'abc'"},
      {"common/navsafe-sim", "--seed -1", "--seed '-1'"},
      {"common/navsafe-sim", "--humans 100000", "--humans '100000'"},
      {"tools/navsafe-bench-policy", "--checkpoint " + ckpt + " --episodes 99999999999",
       "--episodes '99999999999'"},
      {"tools/navsafe-bench-policy", "--checkpoint " + ckpt + " --seed 12x", "--seed '12x'"},
      {"tools/navsafe-bench-policy", "--checkpoint " + ckpt + " --class-shuffle 2,x,0",
       "--class-shuffle 'x'"},
      {"agent/navsafe-agent", "run --checkpoint " + ckpt + " --episodes 0", "--episodes '0'"},
      {"evaluator/navsafe-eval", "live --domain 999", "--domain '999'"},
      {"evaluator/navsafe-eval", "benchmark --timeout 0", "--timeout '0'"},
      {"evaluator/navsafe-eval", "serve-replay --records x --rate 1e-300", "--rate '1e-300'"},
      {"server/navsafe-example-planner", "--episodes x", "--episodes 'x'"},
      {"tools/navsafe", "train --servers x --out " + dir + "/train", "--servers 'x'"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.binary + " " + c.args);
    const Outcome r = Exec(dir, c.binary, c.args);
    EXPECT_EQ(r.rc, 2) << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
  }
  const std::vector<Case> files = {
      {"common/navsafe-sim", "--config " + dir + " --episodes 1", "is a directory"},
      {"common/navsafe-sim", "--config /dev/zero --episodes 1", "not a regular file"},
      {"tools/navsafe-bench-policy", "--checkpoint " + dir + " --episodes 1", "is a directory"},
      {"tools/navsafe-bench-policy",
       "--checkpoint " + ckpt + " --episodes 1 --env-overlay /dev/zero --out-dir " + dir,
       "not a regular file"},
      {"agent/navsafe-agent", "run --checkpoint /dev/zero --episodes 1", "not a regular file"},
  };
  for (const Case& c : files) {
    SCOPED_TRACE(c.binary + " " + c.args);
    const Outcome r = Exec(dir, c.binary, c.args);
    EXPECT_NE(r.rc, 0);
    EXPECT_LT(r.rc, 124) << "timed out or killed";
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
  }
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
