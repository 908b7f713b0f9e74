// navsafe-bench-dds end to end: a short run of every case it has for K = 1
// and 4 (real server and pong processes on loopback) must finish and report
// every figure, or the DDS table in docs/performance.md could not be
// regenerated with it. No speed is asserted (that is the bench's job); an
// shm case that did not get the server's channel fails the run itself.
#include <gtest/gtest.h>

#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "navsafe/common/child_process.h"

namespace navsafe {
namespace server {
namespace {

// The number after "key": in a one-line JSON object; NaN when absent.
double Field(const std::string& line, const std::string& key) {
  const std::string k = "\"" + key + "\": ";
  const size_t p = line.find(k);
  if (p == std::string::npos) return std::nan("");
  return std::strtod(line.c_str() + p + k.size(), nullptr);
}

std::string Text(const std::string& line, const std::string& key) {
  const std::string k = "\"" + key + "\": ";
  size_t p = line.find(k);
  if (p == std::string::npos) return "";
  p += k.size();
  if (line[p] == '"') ++p;
  const size_t e = line.find_first_of("\",}", p);
  return line.substr(p, e - p);
}

TEST(BenchDdsTest, ShortRunReportsEveryCaseWithSaneFigures) {
  ChildProcess bench;
  const std::string log = "/tmp/navsafe-bench-dds-test-" + std::to_string(getpid()) + ".log";
  ASSERT_TRUE(
      bench.Start({NAVSAFE_BENCH_DDS_EXE, "--ks", "1,4", "--rounds", "100", "--json"}, {}, log)
          .ok());
  int code = -1;
  const bool exited = bench.Wait(100.0, &code);
  if (!exited) bench.Kill();
  const std::string out = bench.ReadLog();
  std::remove(log.c_str());
  ASSERT_TRUE(exited) << out;
  ASSERT_EQ(code, 0) << out;
  std::map<std::string, std::string> cases;  // "k/topics" -> line
  std::istringstream in(out);
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] != '{') continue;
    cases[Text(line, "k") + "/" + Text(line, "topics")] = line;
  }
  for (const char* want : {"1/per-env", "1/batch", "1/shm", "4/batch", "4/shm"}) {
    ASSERT_EQ(cases.count(want), 1u) << want << " missing in:\n" << out;
    const std::string& l = cases[want];
    SCOPED_TRACE(l);
    EXPECT_GT(Field(l, "inproc_step_median_us"), 0.0);
    EXPECT_GT(Field(l, "lockstep_rtt_median_us"), 0.0);
    EXPECT_GE(Field(l, "lockstep_rtt_p99_us"), Field(l, "lockstep_rtt_median_us"));
    EXPECT_GT(Field(l, "pingpong_median_us"), 0.0);
    EXPECT_GT(Field(l, "dds_steps_per_s"), 0.0);
    EXPECT_GT(Field(l, "inproc_steps_per_s"), 0.0);
    const double ratio = Field(l, "throughput_ratio");
    EXPECT_NEAR(ratio, Field(l, "dds_steps_per_s") / Field(l, "inproc_steps_per_s"), 0.002);
    const std::string pinned = Text(l, "pinned");
    EXPECT_TRUE(pinned == "true" || pinned == "false") << pinned;
  }
}

}  // namespace
}  // namespace server
}  // namespace navsafe
