// Write errors are never lost (issue 28): navsafe-sim --record and
// navsafe-bench-policy --records on a full disk (/dev/full) exit with an
// error naming the file instead of exit 0 with an empty record, and an
// output folder that cannot be written leaves no partial result files.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "eval_test_util.h"
#include "navsafe/evaluator/results_io.h"

namespace navsafe {
namespace eval {
namespace {

const std::string kBin = NAVSAFE_BINARY_DIR;
const std::string kSrc = NAVSAFE_SOURCE_DIR;

// Runs `cmd` (bounded by timeout 60); its exit status, stderr in *err.
int RunTool(const std::string& dir, const std::string& cmd, std::string* err) {
  const std::string log = dir + "/stderr.log";
  const int rc = std::system(("timeout 60 " + cmd + " > /dev/null 2> " + log).c_str());
  err->clear();
  ReadTextFile(log, err);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(WriteErrors, SimRecordOnAFullDiskIsAnError) {
  const std::string dir = testutil::MakeTempDir("navsafe_write_errors");
  std::string err;
  const std::string sim = kBin + "/common/navsafe-sim --config " + kSrc +
                          "/configs/profiles/paper.pbtxt --episodes 2 --record ";
  EXPECT_EQ(RunTool(dir, sim + dir + "/ok.navrec", &err), 0) << err;
  const int rc = RunTool(dir, sim + "/dev/full", &err);
  EXPECT_NE(rc, 0);
  EXPECT_NE(err.find("/dev/full"), std::string::npos) << err;
  EXPECT_NE(err.find("record write failed"), std::string::npos) << err;
}

TEST(WriteErrors, BenchPolicyRecordsOnAFullDiskIsAnError) {
  const std::string dir = testutil::MakeTempDir("navsafe_write_errors");
  std::string err;
  const std::string bench = kBin + "/tools/navsafe-bench-policy --checkpoint " + kSrc +
                            "/policies/table1/raw.ckpt --episodes 2 --records ";
  const int rc = RunTool(dir, bench + "/dev/full", &err);
  EXPECT_NE(rc, 0);
  EXPECT_NE(err.find("/dev/full"), std::string::npos) << err;
}

TEST(WriteErrors, AnUnwritableOutDirLeavesNoPartialResults) {
  const std::string dir = testutil::MakeTempDir("navsafe_write_errors");
  // A file where the output folder should be: every write fails.
  std::ofstream(dir + "/out") << "a file, not a folder";
  std::string err;
  const std::string bench = kBin + "/tools/navsafe-bench-policy --checkpoint " + kSrc +
                            "/policies/table1/raw.ckpt --episodes 2 --out-dir " + dir + "/out";
  EXPECT_NE(RunTool(dir, bench, &err), 0);
  EXPECT_FALSE(err.empty());
  // Results already in a folder are replaced whole or not at all.
  ASSERT_EQ(RunTool(dir,
                    kBin + "/tools/navsafe-bench-policy --checkpoint " + kSrc +
                        "/policies/table1/raw.ckpt --episodes 2 --out-dir " + dir + "/good",
                    &err),
            0)
      << err;
  for (const auto& e : std::filesystem::directory_iterator(dir + "/good")) {
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
    EXPECT_GT(std::filesystem::file_size(e.path()), 0u) << e.path();
  }
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
