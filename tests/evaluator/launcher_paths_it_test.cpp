// The launcher's paths as a new user runs them, end to end: `navsafe eval`
// and `navsafe demo` with the example planner (which must keep driving
// until the evaluator has its episodes), and `navsafe eval --set hard` /
// `--set crossing` (whose server must play that set). Each run is a real
// launcher with a real server, planner and evaluator on loopback, in a DDS
// domain and partition of its own, bounded by `timeout`; the launcher stops
// every child it started.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <string>

#include "eval_test_util.h"
#include "navsafe/evaluator/results_io.h"

namespace navsafe {
namespace eval {
namespace {

int Shell(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// The environment of one launcher run: loopback transport and a domain /
// partition unique to this test process and `salt`.
std::string DdsEnv(int salt) {
  const int domain = 10 + int((::getpid() * 7 + salt * 31) % 200);
  return "NAVSAFE_TRANSPORT=loopback NAVSAFE_DOMAIN_ID=" + std::to_string(domain) +
         " NAVSAFE_PARTITION=launcher-paths-" + std::to_string(::getpid()) + "-" +
         std::to_string(salt) + " ";
}

struct LaunchRun {
  int rc = -1;
  std::string log;
  AggregateResult result;
  bool has_result = false;
};

// `navsafe ARGS --out DIR/out`, from the source root; at most `limit_s`.
LaunchRun Launch(const std::string& dir, int salt, const std::string& args, int limit_s) {
  const std::string src = NAVSAFE_SOURCE_DIR, bin = NAVSAFE_BINARY_DIR;
  LaunchRun r;
  r.rc = Shell("cd " + src + " && " + DdsEnv(salt) + "timeout -k 5 " + std::to_string(limit_s) +
               " " + bin + "/tools/navsafe " + args + " --out " + dir + "/out > " + dir +
               "/launcher.log 2>&1 < /dev/null");
  ReadTextFile(dir + "/launcher.log", &r.log);
  r.has_result = LoadAggregateJson(dir + "/out/result.json", &r.result).ok();
  return r;
}

TEST(LauncherPaths, EvalWithTheExamplePlannerRunsEveryEpisode) {
  const std::string dir = testutil::MakeTempDir("navsafe_launcher_example");
  const LaunchRun r = Launch(dir, 1, "eval --planner example --episodes 4", 150);
  ASSERT_EQ(r.rc, 0) << r.log;
  ASSERT_TRUE(r.has_result) << r.log;
  EXPECT_EQ(r.result.episodes, 4) << r.log;
  EXPECT_EQ(r.result.complete, 4) << r.log;
  EXPECT_EQ(r.result.config.label, "example planner");
  Shell("rm -rf " + dir);
}

TEST(LauncherPaths, DemoWithTheExamplePlannerRunsEveryEpisodeAndEnds) {
  const std::string dir = testutil::MakeTempDir("navsafe_launcher_demo_example");
  // Not a terminal (stdin is /dev/null): the demo ends after its episodes.
  const LaunchRun r = Launch(dir, 2, "demo --planner example --episodes 3 --port 0", 150);
  ASSERT_EQ(r.rc, 0) << r.log;
  ASSERT_TRUE(r.has_result) << r.log;
  EXPECT_EQ(r.result.complete, 3) << r.log;
  EXPECT_NE(r.log.find("not a terminal: the demo ends here"), std::string::npos) << r.log;
  Shell("rm -rf " + dir);
}

// A policy path that does not exist: the launcher says so and falls back to
// the example planner, which must run every episode too.
TEST(LauncherPaths, FallbackToTheExamplePlannerRunsEveryEpisode) {
  const std::string dir = testutil::MakeTempDir("navsafe_launcher_fallback");
  const LaunchRun r = Launch(dir, 3, "eval --policy " + dir + "/none.ckpt --episodes 3", 150);
  ASSERT_EQ(r.rc, 0) << r.log;
  EXPECT_NE(r.log.find("using the example planner instead"), std::string::npos) << r.log;
  ASSERT_TRUE(r.has_result) << r.log;
  EXPECT_EQ(r.result.complete, 3) << r.log;
  Shell("rm -rf " + dir);
}

// The server plays the set the evaluator counts (15 humans for hard).
TEST(LauncherPaths, EvalOfTheHardSetFinishes) {
  const std::string dir = testutil::MakeTempDir("navsafe_launcher_hard");
  const LaunchRun r = Launch(dir, 4, "eval --planner example --set hard --episodes 3", 150);
  ASSERT_EQ(r.rc, 0) << r.log;
  ASSERT_TRUE(r.has_result) << r.log;
  EXPECT_EQ(r.result.complete, 3) << r.log;
  EXPECT_NE(r.result.config.set_name.find("hard-15"), std::string::npos)
      << r.result.config.set_name;
  Shell("rm -rf " + dir);
}

TEST(LauncherPaths, EvalOfTheCrossingSetFinishes) {
  const std::string dir = testutil::MakeTempDir("navsafe_launcher_crossing");
  const LaunchRun r = Launch(dir, 5, "eval --planner example --set crossing --episodes 3", 150);
  ASSERT_EQ(r.rc, 0) << r.log;
  ASSERT_TRUE(r.has_result) << r.log;
  EXPECT_EQ(r.result.complete, 3) << r.log;
  EXPECT_NE(r.result.config.set_name.find("crossing-7"), std::string::npos)
      << r.result.config.set_name;
  Shell("rm -rf " + dir);
}

// The crowd sets over DDS: the launcher gives the server the set's config
// (benchmark_set), and the evaluator counts that set's episodes.
void ExpectSetFinishes(const std::string& set, int salt) {
  const std::string dir = testutil::MakeTempDir("navsafe_launcher_" + set);
  const LaunchRun r =
      Launch(dir, salt, "eval --planner example --set " + set + " --episodes 3", 100);
  ASSERT_EQ(r.rc, 0) << r.log;
  ASSERT_TRUE(r.has_result) << r.log;
  EXPECT_EQ(r.result.complete, 3) << r.log;
  EXPECT_EQ(r.result.config.set_name.rfind(set, 0), 0u) << r.result.config.set_name;
  Shell("rm -rf " + dir);
}

TEST(LauncherPaths, EvalOfACrowdSuiteFamilyFinishes) { ExpectSetFinishes("corridor", 7); }

TEST(LauncherPaths, EvalOfTheDenseSetFinishes) { ExpectSetFinishes("dense", 8); }

TEST(LauncherPaths, AnUnknownSetIsRefusedBeforeAnythingStarts) {
  const std::string dir = testutil::MakeTempDir("navsafe_launcher_badset");
  const LaunchRun r = Launch(dir, 6, "eval --planner example --set nope --episodes 3", 30);
  EXPECT_EQ(r.rc, 2) << r.log;
  EXPECT_NE(r.log.find("--set"), std::string::npos) << r.log;
  EXPECT_EQ(r.log.find("started"), std::string::npos) << r.log;
  Shell("rm -rf " + dir);
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
