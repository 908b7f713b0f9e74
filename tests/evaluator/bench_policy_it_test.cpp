// navsafe-bench-policy as a user runs it: the shipped raw policy on a few
// benchmark episodes, with and without --env-overlay, and the clear errors
// of an overlay that does not exist or does not fit the checkpoint. Each
// run is bounded by `timeout`.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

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

// Runs the tool on a shipped table1 policy with `args`; returns its exit
// status, stderr in *err.
int BenchPolicy(const std::string& dir, const std::string& args, std::string* err,
                const std::string& policy = "raw") {
  const std::string log = dir + "/stderr.log";
  const std::string cmd = "timeout 60 " + std::string(NAVSAFE_BINARY_DIR) +
                          "/tools/navsafe-bench-policy --checkpoint " + NAVSAFE_SOURCE_DIR +
                          "/policies/table1/" + policy + ".ckpt " + args + " > /dev/null 2> " + log;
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

  // Another variant's settings laid over dz (raw's: base reward, static
  // zones observed) leave dz's reward and observation as they were: the
  // episodes are those of the plain run.
  std::string dz_plain, dz_over;
  const std::string other = Write(dir + "/raw_variant.pbtxt",
                                  "reward { variant: REWARD_BASE }\n"
                                  "observation { zone_model: ZONE_STATIC }\n");
  ASSERT_EQ(BenchPolicy(dir, "--episodes 12 --out-dir " + dir + "/dz_plain", &err, "dz"), 0) << err;
  ASSERT_EQ(
      BenchPolicy(dir, "--episodes 12 --env-overlay " + other + " --out-dir " + dir + "/dz_over",
                  &err, "dz"),
      0)
      << err;
  ASSERT_TRUE(ReadTextFile(dir + "/dz_plain/episodes.csv", &dz_plain).ok());
  ASSERT_TRUE(ReadTextFile(dir + "/dz_over/episodes.csv", &dz_over).ok());
  EXPECT_GT(dz_plain.size(), 100u);
  EXPECT_EQ(dz_plain, dz_over);
  std::system(("rm -rf " + dir).c_str());
}

std::string Read(const std::string& path) {
  std::string text;
  EXPECT_TRUE(ReadTextFile(path, &text).ok()) << path;
  return text;
}

TEST(BenchPolicyCli, ShuffleAblationPlaysBothViewsOnTheSameSeeds) {
  const std::string dir = TempDir();
  std::string err;
  const std::string set = "--set encounter --episodes 12 ";
  ASSERT_EQ(BenchPolicy(dir, set + "--shuffle-ablation --out-dir " + dir + "/ab", &err, "dz"), 0)
      << err;
  ASSERT_EQ(BenchPolicy(dir, set + "--out-dir " + dir + "/t", &err, "dz"), 0) << err;
  ASSERT_EQ(BenchPolicy(dir, set + "--class-shuffle random --out-dir " + dir + "/s", &err, "dz"), 0)
      << err;
  // Its two views are the two runs a user would make by hand, seed for seed.
  const std::string truth = Read(dir + "/ab/true/episodes.csv");
  EXPECT_GT(truth.size(), 100u);
  EXPECT_EQ(truth, Read(dir + "/t/episodes.csv"));
  EXPECT_EQ(Read(dir + "/ab/shuffled/episodes.csv"), Read(dir + "/s/episodes.csv"));
  EXPECT_NE(truth, Read(dir + "/ab/shuffled/episodes.csv"));  // dz reads the classes
  const std::string table = Read(dir + "/ab/table1.md");
  EXPECT_NE(table.find("**Class-shuffle ablation**"), std::string::npos) << table;
  // 12 encounter episodes are 4 seeds of one geometry per class.
  EXPECT_NE(table.find("| dz | d_elder − d_adult | 4 |"), std::string::npos) << table;
  EXPECT_NE(Read(dir + "/ab/true/table1.md").find("| dz (true) |"), std::string::npos);
  EXPECT_NE(Read(dir + "/ab/shuffled/table1.md").find("| dz (shuffled) |"), std::string::npos);

  // raw has no semantic stream: the shuffle changes nothing, the effect is 0.
  ASSERT_EQ(BenchPolicy(dir, set + "--shuffle-ablation --out-dir " + dir + "/raw", &err), 0) << err;
  EXPECT_EQ(Read(dir + "/raw/true/episodes.csv"), Read(dir + "/raw/shuffled/episodes.csv"));
  EXPECT_NE(Read(dir + "/raw/table1.md").find("| 0.000 | [0.000, 0.000] |"), std::string::npos);

  // With a fixed permutation (2,1,0) or a derangement per episode, the
  // ablation's shuffled view is that shuffle's plain run, its true view is
  // still the truth, and the run differs from the uniform shuffle's (whose
  // draws leave some classes their own ids).
  for (const std::string shuffle : {"2,1,0", "derange"}) {
    const std::string ab = dir + "/ab_" + shuffle, plain = dir + "/plain_" + shuffle;
    ASSERT_EQ(
        BenchPolicy(dir, set + "--shuffle-ablation --class-shuffle " + shuffle + " --out-dir " + ab,
                    &err, "dz"),
        0)
        << err;
    ASSERT_EQ(
        BenchPolicy(dir, set + "--class-shuffle " + shuffle + " --out-dir " + plain, &err, "dz"), 0)
        << err;
    EXPECT_EQ(Read(ab + "/true/episodes.csv"), truth) << shuffle;
    EXPECT_EQ(Read(ab + "/shuffled/episodes.csv"), Read(plain + "/episodes.csv")) << shuffle;
    EXPECT_NE(Read(plain + "/episodes.csv"), Read(dir + "/s/episodes.csv")) << shuffle;
  }

  // A record file would hold only one view.
  EXPECT_EQ(BenchPolicy(dir, set + "--shuffle-ablation --records " + dir + "/r.rec", &err), 2);
  EXPECT_NE(err.find("--records"), std::string::npos) << err;
  std::system(("rm -rf " + dir).c_str());
}

// Column `name` of every row of an episodes.csv.
std::vector<std::string> Column(const std::string& csv, const std::string& name) {
  std::istringstream in(csv);
  std::string line, cell;
  std::getline(in, line);
  int col = -1, k = 0;
  for (std::istringstream h(line); std::getline(h, cell, ','); ++k) {
    if (cell == name) col = k;
  }
  std::vector<std::string> out;
  if (col < 0) return out;
  while (std::getline(in, line)) {
    std::istringstream row(line);
    for (k = 0; std::getline(row, cell, ','); ++k) {
      if (k == col) out.push_back(cell);
    }
  }
  return out;
}

TEST(BenchPolicyCli, HumansSetsTheBenchmarkCrowd) {
  const std::string dir = TempDir();
  std::string err;
  ASSERT_EQ(BenchPolicy(dir, "--episodes 6 --humans 0 --out-dir " + dir + "/h0", &err), 0) << err;
  ASSERT_EQ(BenchPolicy(dir, "--episodes 6 --humans 3 --out-dir " + dir + "/h3", &err), 0) << err;
  ASSERT_EQ(BenchPolicy(dir, "--episodes 6 --out-dir " + dir + "/h7", &err), 0) << err;
  const std::string h0 = Read(dir + "/h0/episodes.csv"), h3 = Read(dir + "/h3/episodes.csv"),
                    h7 = Read(dir + "/h7/episodes.csv");
  const std::vector<std::string> none = Column(h0, "adult_count");
  const std::vector<std::string> three = Column(h3, "elder_count");
  const std::vector<std::string> seven = Column(h7, "adult_count");
  ASSERT_EQ(none.size(), 6u) << h0;
  ASSERT_EQ(three.size(), 6u) << h3;
  ASSERT_EQ(seven.size(), 6u) << h7;
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(none[i], "0");
    EXPECT_EQ(three[i], "1");  // round robin: one of each class
    EXPECT_EQ(seven[i], "3");  // the paper's set: 3 adults, 2 children, 2 elders
  }
  std::vector<std::string> seeds0 = Column(h0, "seed"), seeds7 = Column(h7, "seed");
  std::sort(seeds0.begin(), seeds0.end());  // rows come in the order episodes end
  std::sort(seeds7.begin(), seeds7.end());
  EXPECT_EQ(seeds0, seeds7);  // the same seeds, fewer people
  EXPECT_NE(Read(dir + "/h0/table1.md").find("benchmark-0"), std::string::npos);
  EXPECT_NE(Read(dir + "/h3/table1.md").find("benchmark-3"), std::string::npos);

  EXPECT_EQ(BenchPolicy(dir, "--humans -1", &err), 2);
  EXPECT_NE(err.find("--humans '-1': expected an integer in [0, 200]"), std::string::npos) << err;
  EXPECT_EQ(BenchPolicy(dir, "--humans 2x", &err), 2);
  EXPECT_EQ(BenchPolicy(dir, "--set encounter --humans 2", &err), 2);
  EXPECT_NE(err.find("not with --set encounter"), std::string::npos) << err;
  std::system(("rm -rf " + dir).c_str());
}

// --set crossing: the paper set's seeds and crowds, half of the walkers
// crossing the robot's way first. The same policy then meets people far
// closer than on the paper set.
TEST(BenchPolicyCli, CrossingSetBringsWalkersIntoTheRobotsWay) {
  const std::string dir = TempDir();
  std::string err;
  ASSERT_EQ(BenchPolicy(dir, "--episodes 20 --out-dir " + dir + "/paper", &err), 0) << err;
  ASSERT_EQ(BenchPolicy(dir, "--set crossing --episodes 20 --out-dir " + dir + "/cross", &err), 0)
      << err;
  const std::string paper = Read(dir + "/paper/episodes.csv"),
                    cross = Read(dir + "/cross/episodes.csv");
  std::vector<std::string> sp = Column(paper, "seed"), sc = Column(cross, "seed");
  std::sort(sp.begin(), sp.end());
  std::sort(sc.begin(), sc.end());
  ASSERT_EQ(sp.size(), 20u);
  EXPECT_EQ(sp, sc);  // the same seeds
  for (const std::string& n : Column(cross, "adult_count")) EXPECT_EQ(n, "3");
  // Mean over the episodes of the nearest any person came.
  const auto nearest = [](const std::string& csv) {
    double sum = 0;
    const auto a = Column(csv, "adult_min_dist_m"), c = Column(csv, "child_min_dist_m"),
               e = Column(csv, "elder_min_dist_m");
    for (size_t i = 0; i < a.size(); ++i) {
      sum += std::min({std::stod(a[i]), std::stod(c[i]), std::stod(e[i])});
    }
    return sum / double(a.size());
  };
  EXPECT_LT(nearest(cross), 0.7 * nearest(paper)) << nearest(cross) << " vs " << nearest(paper);
  EXPECT_NE(Read(dir + "/cross/table1.md").find("crossing-7"), std::string::npos);
  EXPECT_EQ(BenchPolicy(dir, "--set crossed", &err), 2);
  EXPECT_NE(err.find("--set must be one of paper|hard|crossing|dense"), std::string::npos) << err;
  std::system(("rm -rf " + dir).c_str());
}

// A crowd-suite set: the policy's result, and beside it the straight-to-goal
// floor on the same seeds (OUT/floor), which the planner alone also gives.
TEST(BenchPolicyCli, SuiteSetPrintsTheStraightToGoalFloorOnTheSameSeeds) {
  const std::string dir = TempDir();
  std::string err;
  ASSERT_EQ(BenchPolicy(dir, "--set standing --episodes 12 --out-dir " + dir + "/run", &err), 0)
      << err;
  const std::string table = Read(dir + "/run/table1.md");
  EXPECT_NE(table.find("Straight-to-goal floor** (standing, 12 episodes)"), std::string::npos)
      << table;
  std::vector<std::string> sp = Column(Read(dir + "/run/episodes.csv"), "seed"),
                           sf = Column(Read(dir + "/run/floor/episodes.csv"), "seed");
  std::sort(sp.begin(), sp.end());
  std::sort(sf.begin(), sf.end());
  ASSERT_EQ(sp.size(), 12u);
  EXPECT_EQ(sp, sf);
  // The planner alone, from a profile, gives the same floor.
  const std::string cmd = "timeout 60 " + std::string(NAVSAFE_BINARY_DIR) +
                          "/tools/navsafe-bench-policy --planner straight --env " +
                          NAVSAFE_SOURCE_DIR + "/configs/profiles/table1.pbtxt --set standing " +
                          "--episodes 12 --out-dir " + dir + "/straight > /dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_EQ(Read(dir + "/straight/episodes.csv"), Read(dir + "/run/floor/episodes.csv"));
  // Off, no floor; a planner that is not one is refused.
  ASSERT_EQ(
      BenchPolicy(dir, "--set standing --episodes 4 --floor off --out-dir " + dir + "/off", &err),
      0);
  EXPECT_EQ(Read(dir + "/off/table1.md").find("Straight-to-goal floor"), std::string::npos);
  EXPECT_EQ(BenchPolicy(dir, "--planner bug2", &err), 2);
  EXPECT_NE(err.find("--planner must be policy"), std::string::npos) << err;
  EXPECT_EQ(BenchPolicy(dir, "--planner straight", &err), 2);
  EXPECT_NE(err.find("runs without --checkpoint"), std::string::npos) << err;
  std::system(("rm -rf " + dir).c_str());
}

// The trio set: each seed three times, the labels rotated over the same
// spots, every episode holding all three classes.
TEST(BenchPolicyCli, TrioSetRotatesTheLabelsPerSeed) {
  const std::string dir = TempDir();
  std::string err;
  ASSERT_EQ(BenchPolicy(dir, "--set trio --episodes 9 --out-dir " + dir, &err, "dz"), 0) << err;
  const std::string csv = Read(dir + "/episodes.csv");
  std::vector<std::string> seeds = Column(csv, "seed");
  ASSERT_EQ(seeds.size(), 9u);
  std::sort(seeds.begin(), seeds.end());
  EXPECT_EQ(seeds[0], seeds[2]);  // three episodes a seed
  EXPECT_NE(seeds[2], seeds[3]);
  for (const std::string& n : Column(csv, "elder_count")) EXPECT_EQ(n, "1");
  EXPECT_NE(Read(dir + "/table1.md").find("Paired class gaps** (trio)"), std::string::npos);
  std::system(("rm -rf " + dir).c_str());
}

// --baseline: the class-blind policy on the same seeds (OUT/baseline), and
// the semantic-excess table; the baseline against itself has no excess.
TEST(BenchPolicyCli, BaselineGivesTheSemanticExcessOnTheSameSeeds) {
  const std::string dir = TempDir();
  std::string err;
  const std::string raw = std::string(NAVSAFE_SOURCE_DIR) + "/policies/table1/raw.ckpt";
  ASSERT_EQ(BenchPolicy(dir,
                        "--set trio --episodes 6 --shuffle-ablation --baseline " + raw +
                            " --out-dir " + dir + "/dz",
                        &err, "dz"),
            0)
      << err;
  std::vector<std::string> base_seeds = Column(Read(dir + "/dz/baseline/episodes.csv"), "seed");
  std::vector<std::string> true_seeds = Column(Read(dir + "/dz/true/episodes.csv"), "seed");
  std::sort(base_seeds.begin(), base_seeds.end());  // rows come in the order episodes end
  std::sort(true_seeds.begin(), true_seeds.end());
  EXPECT_EQ(base_seeds.size(), 6u);
  EXPECT_EQ(base_seeds, true_seeds);
  const std::string table = Read(dir + "/dz/table1.md");
  EXPECT_NE(table.find("**Semantic excess over the baseline** (trio, baseline raw"),
            std::string::npos)
      << table;
  EXPECT_NE(table.find("| dz | d_elder − d_adult | 2 |"), std::string::npos) << table;
  // raw against itself: G − G_baseline is exactly zero on every pair.
  ASSERT_EQ(
      BenchPolicy(dir, "--set trio --episodes 6 --baseline " + raw + " --out-dir " + dir + "/raw",
                  &err, "raw"),
      0)
      << err;
  const std::string self = Read(dir + "/raw/table1.md");
  EXPECT_NE(self.find("| 0.000 | [0.000, 0.000] | – | – |"), std::string::npos) << self;
  EXPECT_EQ(BenchPolicy(dir, "--baseline " + raw + " --records " + dir + "/r.navrec", &err), 2);
  EXPECT_NE(err.find("without --baseline"), std::string::npos) << err;
  std::system(("rm -rf " + dir).c_str());
}

TEST(BenchPolicyCli, ShuffleCeilingReadsTheRunsSuccessfulEpisodes) {
  const std::string dir = TempDir();
  std::string err;
  ASSERT_EQ(BenchPolicy(dir, "--episodes 20 --shuffle-ceiling --out-dir " + dir + "/c", &err), 0)
      << err;
  const std::string csv = Read(dir + "/c/episodes.csv");
  const auto outcome = Column(csv, "outcome"), elder = Column(csv, "elder_min_dist_m");
  const auto start = Column(csv, "elder_start_dist_m"), end = Column(csv, "elder_end_dist_m");
  ASSERT_EQ(outcome.size(), 20u);
  ASSERT_EQ(start.size(), 20u);
  int n = 0;
  double sum = 0;
  for (size_t i = 0; i < outcome.size(); ++i) {
    // The nearest elder at the start and at the end is never nearer than the
    // episode's closest approach.
    EXPECT_GE(std::stod(start[i]) + 1e-9, std::stod(elder[i]));
    EXPECT_GE(std::stod(end[i]) + 1e-9, std::stod(elder[i]));
    if (outcome[i] != "success") continue;
    ++n;
    sum += std::stod(elder[i]);
  }
  ASSERT_GT(n, 10);
  const std::string md = Read(dir + "/c/shuffle_ceiling.md");
  EXPECT_NE(md.find("**Class-shuffle ceiling** (benchmark-7, " + std::to_string(n) +
                    " successful episodes)"),
            std::string::npos)
      << md;
  // Without berths the robot is the run itself, and no reading removes anything.
  char row[96];
  std::snprintf(row, sizeof(row), "| 0.0 / 0.0 / 0.0 | %.2f |", sum / n);
  const size_t at = md.find(row);
  ASSERT_NE(at, std::string::npos) << row << "\n" << md;
  const std::string line = md.substr(at, md.find('\n', at) - at);
  EXPECT_NE(line.find("| 0 % | 0 % | 0 % |"), std::string::npos) << line;
  EXPECT_NE(md.find("| 0.0 / ∞ / ∞ |"), std::string::npos) << md;

  // It reads the true classes of a plain run.
  EXPECT_EQ(BenchPolicy(dir, "--episodes 4 --shuffle-ceiling --shuffle-ablation", &err), 2);
  EXPECT_NE(err.find("--shuffle-ceiling reads a run with the true classes"), std::string::npos)
      << err;
  EXPECT_EQ(BenchPolicy(dir, "--episodes 4 --shuffle-ceiling --class-shuffle derange", &err), 2);

  // An encounter episode holds one person: the ceiling cannot be read, says
  // so, and the run's own files are kept.
  EXPECT_EQ(
      BenchPolicy(dir, "--set encounter --episodes 3 --shuffle-ceiling --out-dir " + dir + "/e",
                  &err),
      2);
  EXPECT_NE(err.find("no complete successful episode holds every class"), std::string::npos) << err;
  EXPECT_EQ(Column(Read(dir + "/e/episodes.csv"), "outcome").size(), 3u);
  std::system(("rm -rf " + dir).c_str());
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
