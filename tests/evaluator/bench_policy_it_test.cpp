// navsafe-bench-policy as a user runs it: the shipped raw policy on a few
// benchmark episodes, with and without --env-overlay, and the clear errors
// of an overlay that does not exist or does not fit the checkpoint. Each
// run is bounded by `timeout`.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <string>

#include "eval_test_util.h"
#include "navsafe/evaluator/results_io.h"

namespace navsafe {
namespace eval {
namespace {

std::string TempDir() { return testutil::MakeTempDir("navsafe_bench_policy"); }

std::string Write(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
  return path;
}

// Runs the tool with `args`; returns its exit status, stderr in *err.
int BenchPolicy(const std::string& dir, const std::string& args, std::string* err) {
  const std::string log = dir + "/stderr.log";
  const std::string cmd = "timeout 60 " + std::string(NAVSAFE_BINARY_DIR) +
                          "/tools/navsafe-bench-policy --checkpoint " + NAVSAFE_SOURCE_DIR +
                          "/policies/table1/raw.ckpt " + args + " > /dev/null 2> " + log;
  const int rc = std::system(cmd.c_str());
  err->clear();
  ReadTextFile(log, err);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(BenchPolicyCli, EnvOverlayEvaluatesTheCheckpointInAnotherWorld) {
  const std::string dir = TempDir();
  std::string err, plain, cluttered;
  ASSERT_EQ(BenchPolicy(dir, "--episodes 12 --out-dir " + dir + "/plain", &err), 0) << err;
  const std::string overlay =
      Write(dir + "/clutter.pbtxt",
            "world { num_static_obstacles: 12 obstacle_min_size_m: 1 obstacle_max_size_m: 4 }");
  ASSERT_EQ(
      BenchPolicy(
          dir, "--episodes 12 --env-overlay " + overlay + " --out-dir " + dir + "/cluttered", &err),
      0)
      << err;
  ASSERT_TRUE(ReadTextFile(dir + "/plain/episodes.csv", &plain).ok());
  ASSERT_TRUE(ReadTextFile(dir + "/cluttered/episodes.csv", &cluttered).ok());
  EXPECT_GT(plain.size(), 100u);
  EXPECT_GT(cluttered.size(), 100u);
  EXPECT_NE(plain, cluttered);  // same seeds, other worlds: other episodes

  // An overlay that changes the observation's layout is refused, by name.
  const std::string beams = Write(dir + "/beams.pbtxt", "lidar { num_beams: 180 }");
  EXPECT_EQ(
      BenchPolicy(dir, "--episodes 2 --env-overlay " + beams + " --out-dir " + dir + "/b", &err),
      2);
  EXPECT_NE(err.find("num_beams"), std::string::npos) << err;
  EXPECT_EQ(BenchPolicy(
                dir, "--episodes 2 --env-overlay " + dir + "/missing.pbtxt --out-dir " + dir + "/m",
                &err),
            2);
  EXPECT_NE(err.find(dir + "/missing.pbtxt"), std::string::npos) << err;
  std::system(("rm -rf " + dir).c_str());
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
