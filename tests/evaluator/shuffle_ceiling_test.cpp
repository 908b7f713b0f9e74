// ComputeShuffleCeiling against hand-computed episodes: the berth model,
// the caps from the start and end distances, the three permutation readings,
// which episodes are used, and the refusals.
#include "navsafe/evaluator/shuffle_ceiling.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace navsafe {
namespace eval {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

ClassEpisodeStats K(double d, double start, double end) {
  ClassEpisodeStats c;
  c.present = true;
  c.count = 1;
  c.min_dist_m = d;
  c.start_dist_m = start;
  c.end_dist_m = end;
  return c;
}

EpisodeResult Ep(uint64_t id, Outcome o, ClassEpisodeStats a, ClassEpisodeStats c,
                 ClassEpisodeStats e, bool complete = true) {
  EpisodeResult r;
  r.key = {"srv", 0, id};
  r.seed = id;
  r.outcome = o;
  r.complete = complete;
  r.class_names = {"adult", "child", "elder"};
  r.classes = {a, c, e};
  return r;
}

// Two successful episodes (caps: adult 4 and 2.5, child 3 and 5, elder 8
// and 6) and two that must be left out.
std::vector<EpisodeResult> HandEpisodes() {
  return {Ep(1, Outcome::kSuccess, K(1, 5, 4), K(2, 3, 6), K(3, 8, 10)),
          Ep(2, Outcome::kSuccess, K(2, 2.5, 9), K(4, 5, kNaN), K(5, 6, 7)),
          Ep(3, Outcome::kCollision, K(0.1, 9, 9), K(9, 9, 9), K(9, 9, 9)),
          Ep(4, Outcome::kSuccess, K(0.1, 9, 9), K(9, 9, 9), K(9, 9, 9), false)};
}

TEST(ShuffleCeiling, BerthModelAndTheThreeReadings) {
  ShuffleCeiling c;
  ASSERT_TRUE(ComputeShuffleCeiling(HandEpisodes(), "elder", "adult",
                                    {{0, 0, 0}, {0, 0, kInf}, {0, 0, 3}}, &c)
                  .ok());
  EXPECT_EQ(c.episodes, 2);
  ASSERT_EQ(c.readings.size(), 3u);

  // No berth: every reading is the natural gap, (3+5)/2 − (1+2)/2.
  const CeilingReading& none = c.readings[0];
  EXPECT_DOUBLE_EQ(none.truth_m, 2.5);
  EXPECT_DOUBLE_EQ(none.uniform_m, 2.5);
  EXPECT_DOUBLE_EQ(none.derange_m, 2.5);
  EXPECT_DOUBLE_EQ(none.swap_m, 2.5);

  // An unbounded elder berth: an elder told "elder" is held at its caps,
  // (8+6)/2 = 7, otherwise 4; an adult told "elder" at (4+2.5)/2 = 3.25,
  // otherwise 1.5.
  const CeilingReading& far = c.readings[1];
  EXPECT_DOUBLE_EQ(far.d_hi_m, 7.0);
  EXPECT_DOUBLE_EQ(far.d_lo_m, 1.5);
  EXPECT_DOUBLE_EQ(far.truth_m, 5.5);
  // Uniform: each label a third of the time for both: (7+4+4)/3 − (3.25+1.5+1.5)/3.
  EXPECT_NEAR(far.uniform_m, 5.0 - 6.25 / 3.0, 1e-12);
  // The two 3-cycles: elder told adult and adult told child (4 − 1.5), elder
  // told child and adult told elder (4 − 3.25).
  EXPECT_DOUBLE_EQ(far.derange_m, (2.5 + 0.75) / 2.0);
  EXPECT_DOUBLE_EQ(far.swap_m, 0.75);
  EXPECT_NEAR(far.Removed(far.uniform_m), (5.5 - (5.0 - 6.25 / 3.0)) / 5.5, 1e-12);

  // A 3 m berth moves no elder (both already farther) but the adults told
  // "elder": max(1, 3) = 3, and max(2, 3) capped at 2.5.
  const CeilingReading& three = c.readings[2];
  EXPECT_DOUBLE_EQ(three.d_hi_m, 4.0);
  EXPECT_DOUBLE_EQ(three.swap_m, 4.0 - 2.75);

  const std::string md = ShuffleCeilingMarkdown(c);
  EXPECT_NE(md.find("| berth m (adult / child / elder) |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 0.0 / 0.0 / ∞ | 7.00 | 1.50 | 5.50 | 47 % | 70 % | 86 % |"),
            std::string::npos)
      << md;
}

TEST(ShuffleCeiling, StandardBerthsAndRefusals) {
  const std::vector<std::string> names = {"adult", "child", "elder"};
  const auto b = StandardCeilingBerths(names, "elder", "adult", {0, 5, kInf});
  const std::vector<std::vector<double>> want = {
      {0, 0, 0}, {0, 0, 5}, {0, 0, kInf}, {0, 5, 5}, {0, kInf, kInf}};
  EXPECT_EQ(b, want);
  EXPECT_TRUE(StandardCeilingBerths(names, "robot", "adult", {1}).empty());

  ShuffleCeiling c;
  EXPECT_FALSE(ComputeShuffleCeiling(HandEpisodes(), "robot", "adult", {{0, 0, 0}}, &c).ok());
  EXPECT_FALSE(ComputeShuffleCeiling(HandEpisodes(), "elder", "elder", {{0, 0, 0}}, &c).ok());
  EXPECT_FALSE(ComputeShuffleCeiling(HandEpisodes(), "elder", "adult", {{0, 0}}, &c).ok());
  EXPECT_FALSE(ComputeShuffleCeiling(HandEpisodes(), "elder", "adult", {{0, -1, 0}}, &c).ok());
  EXPECT_FALSE(ComputeShuffleCeiling(HandEpisodes(), "elder", "adult", {{0, kNaN, 0}}, &c).ok());
  std::vector<EpisodeResult> failed = HandEpisodes();
  for (auto& r : failed) r.outcome = Outcome::kTimeout;
  const Status st = ComputeShuffleCeiling(failed, "elder", "adult", {{0, 0, 0}}, &c);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.ToString().find("no complete successful episode"), std::string::npos)
      << st.ToString();
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
