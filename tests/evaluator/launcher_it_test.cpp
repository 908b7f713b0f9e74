// The launcher's `navsafe eval` end to end, as a user runs it: a server,
// the shipped dz_obstacles policy as its own process and the evaluator over
// DDS (loopback transport, the launcher's own domain and partition), a few
// benchmark episodes. The policy was trained among random obstacles; the
// server must still play SPEC §8's empty arena (the launcher lays
// configs/eval/empty_arena.pbtxt on the policy's env config), and the
// result must equal the in-process benchmark of the same seeds. Bounded by
// `timeout`; the launcher stops every child it started.
#include <gtest/gtest.h>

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

TEST(LauncherEval, ObstacleTrainedPolicyIsBenchmarkedInTheEmptyArena) {
  const std::string dir = testutil::MakeTempDir("navsafe_launcher");
  const std::string src = NAVSAFE_SOURCE_DIR, bin = NAVSAFE_BINARY_DIR;
  const std::string policy = src + "/policies/table1/dz_obstacles.ckpt";
  const int rc = Shell("cd " + src + " && NAVSAFE_TRANSPORT=loopback timeout -k 5 150 " + bin +
                       "/tools/navsafe eval --policy " + policy + " --episodes 8 --out " + dir +
                       "/dds > " + dir + "/launcher.log 2>&1");
  std::string log;
  ReadTextFile(dir + "/launcher.log", &log);
  ASSERT_EQ(rc, 0) << log;
  AggregateResult dds;
  const Status st = LoadAggregateJson(dir + "/dds/result.json", &dds);
  ASSERT_TRUE(st.ok()) << st.ToString() << "\n" << log;
  EXPECT_EQ(dds.complete, 8) << log;

  // The same seeds in process, in the empty arena by construction.
  ASSERT_EQ(Shell("timeout 60 " + bin + "/tools/navsafe-bench-policy --checkpoint " + policy +
                  " --episodes 8 --out-dir " + dir + "/inproc > /dev/null 2>&1"),
            0);
  AggregateResult inproc;
  ASSERT_TRUE(LoadAggregateJson(dir + "/inproc/result.json", &inproc).ok());
  EXPECT_EQ(dds.success, inproc.success);
  EXPECT_EQ(dds.collision, inproc.collision);
  EXPECT_NEAR(dds.path_length_m.value, inproc.path_length_m.value, 0.05);
  Shell("rm -rf " + dir);
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
