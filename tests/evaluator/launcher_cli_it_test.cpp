// The launcher's own command line (CLI11) as a user meets it: --version,
// help per subcommand (not the global usage repeated), colour only on a
// terminal and never with NO_COLOR, and errors that name the fix (a live
// page port in use: --port 0). Terminals are real pseudo-terminals made by
// util-linux `script`; every run is bounded by `timeout`.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <string>

#include "eval_test_util.h"
#include "navsafe/evaluator/results_io.h"

namespace navsafe {
namespace eval {
namespace {

struct Outcome {
  int rc = -1;
  std::string out, err;
};

Outcome Exec(const std::string& dir, const std::string& env_and_args) {
  const std::string out = dir + "/stdout.log", err = dir + "/stderr.log";
  const std::string cmd = "cd " + std::string(NAVSAFE_SOURCE_DIR) + " && " + env_and_args + " > " +
                          out + " 2> " + err + " < /dev/null";
  const int rc = std::system(cmd.c_str());
  Outcome r;
  r.rc = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  ReadTextFile(out, &r.out);
  ReadTextFile(err, &r.err);
  return r;
}

std::string Launcher() { return std::string(NAVSAFE_BINARY_DIR) + "/tools/navsafe"; }

TEST(LauncherCli, VersionNamesTheSourceBuildTypeAndIsaLevel) {
  const std::string dir = testutil::MakeTempDir("navsafe_launcher_version");
  const Outcome r = Exec(dir, "timeout 10 " + Launcher() + " --version");
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.out.rfind("navsafe ", 0), 0u) << r.out;
  EXPECT_NE(r.out.find("x86-64-v"), std::string::npos) << r.out;
  bool typed = false;
  for (const char* t : {"(Release, ", "(Debug, ", "(RelWithDebInfo, ", "(MinSizeRel, "})
    typed = typed || r.out.find(t) != std::string::npos;
  EXPECT_TRUE(typed) << "no build type: " << r.out;
  // The commit the build was configured at (git describe), or "unknown"
  // outside a git checkout.
  EXPECT_EQ(r.out.find("navsafe  ("), std::string::npos) << r.out;
  EXPECT_EQ(r.err, "");
}

TEST(LauncherCli, HelpIsPerSubcommand) {
  const std::string dir = testutil::MakeTempDir("navsafe_launcher_help");
  const Outcome demo = Exec(dir, "timeout 10 " + Launcher() + " demo --help");
  ASSERT_EQ(demo.rc, 0) << demo.err;
  EXPECT_NE(demo.out.find("usage: navsafe demo"), std::string::npos) << demo.out;
  EXPECT_NE(demo.out.find("--planner"), std::string::npos) << demo.out;
  EXPECT_EQ(demo.out.find("--servers"), std::string::npos) << "train's flags in demo's help";
  const Outcome train = Exec(dir, "timeout 10 " + Launcher() + " train -h");
  ASSERT_EQ(train.rc, 0) << train.err;
  EXPECT_NE(train.out.find("usage: navsafe train"), std::string::npos) << train.out;
  EXPECT_NE(train.out.find("--servers"), std::string::npos) << train.out;
  EXPECT_EQ(train.out.find("--planner"), std::string::npos) << "demo's flags in train's help";
  const Outcome compare = Exec(dir, "timeout 10 " + Launcher() + " compare --help");
  ASSERT_EQ(compare.rc, 0) << compare.err;
  EXPECT_NE(compare.out.find("usage: navsafe compare"), std::string::npos) << compare.out;
  // A bad flag of a subcommand: the error and that subcommand's usage.
  const Outcome bad = Exec(dir, "timeout 10 " + Launcher() + " eval --planner nobody");
  EXPECT_EQ(bad.rc, 2);
  EXPECT_NE(bad.err.find("--planner"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("usage: navsafe eval"), std::string::npos) << bad.err;
  EXPECT_EQ(bad.out, "");
}

// The launcher on a pseudo-terminal (`script`), with and without NO_COLOR,
// and with its stderr going to a file.
TEST(LauncherCli, ColourOnlyOnATerminalAndNeverWithNoColor) {
  if (std::system("command -v script > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "util-linux `script` is not installed";
  }
  const std::string dir = testutil::MakeTempDir("navsafe_launcher_colour");
  // An error path that prints at once and starts nothing.
  const std::string run = Launcher() + " eval --set nope";
  const Outcome tty = Exec(dir, "TERM=xterm timeout 20 script -qec '" + run + "' /dev/null");
  EXPECT_NE(tty.out.find("\033["), std::string::npos) << "no colour on a terminal: " << tty.out;
  EXPECT_NE(tty.out.find("--set must be paper, hard, crossing, dense"), std::string::npos)
      << tty.out;
  const Outcome no_color =
      Exec(dir, "TERM=xterm NO_COLOR=1 timeout 20 script -qec '" + run + "' /dev/null");
  EXPECT_NE(no_color.out.find("--set must be paper, hard, crossing, dense"), std::string::npos)
      << no_color.out;
  EXPECT_EQ(no_color.out.find("\033["), std::string::npos) << "colour despite NO_COLOR";
  const Outcome piped = Exec(dir, "TERM=xterm timeout 20 " + run);
  EXPECT_NE(piped.err.find("--set must be paper, hard, crossing, dense"), std::string::npos);
  EXPECT_EQ(piped.err.find("\033["), std::string::npos) << "colour into a file";
}

// A live page port in use: the launcher says so and how to fix it, before
// it starts any process.
TEST(LauncherCli, APortInUseIsNamedWithTheFix) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
  ASSERT_EQ(::listen(fd, 1), 0);
  socklen_t len = sizeof(a);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  const std::string port = std::to_string(ntohs(a.sin_port));
  const std::string dir = testutil::MakeTempDir("navsafe_launcher_port");
  const Outcome r = Exec(dir, "NAVSAFE_TRANSPORT=loopback timeout 30 " + Launcher() +
                                  " demo --planner example --episodes 1 --port " + port +
                                  " --out " + dir + "/out");
  ::close(fd);
  EXPECT_EQ(r.rc, 1) << r.err;
  EXPECT_NE(r.err.find("127.0.0.1:" + port), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--port 0"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("started"), std::string::npos) << "started processes:\n" << r.err;
  std::system(("rm -rf " + dir).c_str());
}

// No server in the domain: the error says where it looked and how to start
// one (here through navsafe-agent run, which waits for servers).
TEST(LauncherCli, NoServerFoundSaysWhereItLookedAndHowToStartOne) {
  const std::string dir = testutil::MakeTempDir("navsafe_no_server");
  const std::string domain = std::to_string(10 + (::getpid() * 13) % 200);
  const std::string partition = "no-server-" + std::to_string(::getpid());
  const Outcome r =
      Exec(dir, "NAVSAFE_TRANSPORT=loopback timeout 60 " + std::string(NAVSAFE_BINARY_DIR) +
                    "/agent/navsafe-agent run --backend dds --checkpoint " +
                    testutil::SourcePath("policies/table1/dz.ckpt") + " --episodes 1 --domain " +
                    domain + " --partition " + partition + " --discovery-timeout 1");
  EXPECT_NE(r.rc, 0);
  EXPECT_LT(r.rc, 124) << "timed out";
  const std::string all = r.out + r.err;
  EXPECT_NE(all.find("domain " + domain), std::string::npos) << all;
  EXPECT_NE(all.find(partition), std::string::npos) << all;
  EXPECT_NE(all.find("navsafe-server --config"), std::string::npos) << all;
  std::system(("rm -rf " + dir).c_str());
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
