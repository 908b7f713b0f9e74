// Aggregator and outputs against hand-computed values: rates with Wilson
// intervals, t intervals, per-class means over the episodes where the class
// is present, d_avg/t_avg as the mean over classes, incomplete episodes
// excluded; CSV / JSON / Markdown outputs and their round trips.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>

#include "navsafe/evaluator/aggregate.h"
#include "navsafe/evaluator/results_io.h"
#include "navsafe/evaluator/stats.h"

namespace navsafe {
namespace eval {
namespace {

ClassEpisodeStats C(double min_d, int64_t hs, int64_t hd, int64_t as, int64_t ad, bool closer) {
  ClassEpisodeStats c;
  c.present = true;
  c.count = 1;
  c.min_dist_m = min_d;
  c.human_steps_static = hs;
  c.human_steps_dynamic = hd;
  c.any_steps_static = as;
  c.any_steps_dynamic = ad;
  c.closer_than_threshold = closer;
  return c;
}
ClassEpisodeStats Absent() { return ClassEpisodeStats(); }

EpisodeResult E(uint64_t id, Outcome o, int steps, double path, ClassEpisodeStats a,
                ClassEpisodeStats c, ClassEpisodeStats e, bool complete = true) {
  EpisodeResult r;
  r.key = {"srv", 0, id};
  r.seed = 1000 + id;
  r.outcome = o;
  r.complete = complete;
  if (!complete) r.incomplete_reason = "server lost";
  r.steps = steps;
  r.dt_s = 0.1;
  r.time_s = 0.1 * steps;
  r.path_length_m = path;
  r.class_names = {"adult", "child", "elder"};
  r.classes = {a, c, e};
  r.samples = steps + 1;
  return r;
}

// The five hand episodes (see the expected values in the tests).
std::vector<EpisodeResult> HandEpisodes() {
  return {
      E(1, Outcome::kSuccess, 100, 8.0, C(1.0, 10, 20, 5, 15, true), Absent(),
        C(2.0, 0, 4, 0, 4, false)),
      E(2, Outcome::kSuccess, 200, 12.0, C(2.0, 0, 0, 0, 0, false), C(1.2, 6, 8, 6, 8, true),
        C(3.0, 2, 0, 0, 0, false)),
      E(3, Outcome::kCollision, 50, 3.0, C(0.5, 30, 30, 10, 10, true), Absent(), Absent()),
      E(4, Outcome::kTimeout, 512, 20.0, C(3.1, 0, 0, 0, 0, false), C(2.0, 0, 0, 0, 0, false),
        C(4.0, 0, 0, 0, 0, false)),
      // Incomplete: must not enter any rate or mean.
      E(5, Outcome::kAborted, 10, 1.0, C(0.1, 99, 99, 99, 99, true), C(0.1, 99, 99, 99, 99, true),
        C(0.1, 99, 99, 99, 99, true), false),
  };
}

TEST(Stats, WilsonReferenceValues) {
  // Reference values (Newcombe 1998, Table I; and direct evaluation).
  Interval iv = WilsonInterval(1, 3);
  EXPECT_NEAR(iv.lo, 0.0615, 1e-4);
  EXPECT_NEAR(iv.hi, 0.7923, 1e-4);
  iv = WilsonInterval(2, 4);
  EXPECT_NEAR(iv.lo, 0.1500, 1e-4);
  EXPECT_NEAR(iv.hi, 0.8500, 1e-4);
  iv = WilsonInterval(0, 10);
  EXPECT_NEAR(iv.lo, 0.0, 1e-12);
  EXPECT_NEAR(iv.hi, 0.2775, 1e-4);
  iv = WilsonInterval(0, 0);
  EXPECT_TRUE(std::isnan(iv.lo));
}

TEST(Stats, StudentTAndMeanInterval) {
  EXPECT_NEAR(StudentT975(1), 12.7062, 1e-4);
  EXPECT_NEAR(StudentT975(10), 2.2281, 1e-4);
  EXPECT_NEAR(StudentT975(31), 2.0395, 2e-4);
  EXPECT_NEAR(StudentT975(60), 2.0003, 2e-4);
  EXPECT_NEAR(StudentT975(120), 1.9799, 2e-4);
  // {1, 2, 3}: mean 2, s 1, half width t(2)·1/√3 = 4.3027/1.7321 = 2.4842.
  const Estimate m = MeanEstimate({1.0, 2.0, 3.0});
  EXPECT_NEAR(m.value, 2.0, 1e-12);
  EXPECT_NEAR(m.lo, 2.0 - 2.4842, 1e-4);
  EXPECT_NEAR(m.hi, 2.0 + 2.4842, 1e-4);
  EXPECT_EQ(m.n, 3);
  EXPECT_TRUE(std::isnan(MeanEstimate({}).value));
}

TEST(Stats, BootstrapIsDeterministicAndBracketsTheMean) {
  std::vector<double> x;
  for (int i = 0; i < 200; ++i) x.push_back(double(i % 10));
  auto stat = [&x](const std::vector<size_t>& idx) {
    double s = 0;
    for (size_t i : idx) s += x[i];
    return s / double(idx.size());
  };
  const Estimate a = BootstrapEstimate(x.size(), stat, 500, 7);
  const Estimate b = BootstrapEstimate(x.size(), stat, 500, 7);
  EXPECT_EQ(a.lo, b.lo);
  EXPECT_EQ(a.hi, b.hi);
  EXPECT_NEAR(a.value, 4.5, 1e-12);
  EXPECT_LT(a.lo, 4.5);
  EXPECT_GT(a.hi, 4.5);
  // Close to the t interval for a mean: half width ≈ 1.96·2.88/√200 = 0.40.
  EXPECT_NEAR(a.hi - a.lo, 0.80, 0.2);
}

TEST(Aggregator, HandComputedRatesMeansAndClassAverages) {
  AggregateConfig cfg;
  cfg.label = "ours-raw";
  cfg.variant = "raw";
  Aggregator agg(cfg);
  for (const EpisodeResult& r : HandEpisodes()) agg.Add(r);
  const AggregateResult a = agg.Compute();
  EXPECT_EQ(a.episodes, 5);
  EXPECT_EQ(a.complete, 4);
  EXPECT_EQ(a.incomplete, 1);
  EXPECT_EQ(a.success, 2);
  EXPECT_EQ(a.collision, 1);
  EXPECT_EQ(a.timeout, 1);
  EXPECT_NEAR(a.success_rate.value, 0.5, 1e-12);
  EXPECT_NEAR(a.success_rate.lo, 0.1500, 1e-4);
  EXPECT_NEAR(a.success_rate.hi, 0.8500, 1e-4);
  EXPECT_NEAR(a.collision_rate.value, 0.25, 1e-12);
  EXPECT_NEAR(a.collision_rate.lo, 0.0456, 1e-4);
  EXPECT_NEAR(a.collision_rate.hi, 0.6994, 1e-4);
  // Successes: 10 s and 20 s; t(1) = 12.7062, s = 7.0711: ±63.53.
  EXPECT_NEAR(a.time_to_goal_s.value, 15.0, 1e-12);
  EXPECT_NEAR(a.time_to_goal_s.hi, 15.0 + 63.531, 1e-2);
  EXPECT_NEAR(a.path_length_m.value, 10.0, 1e-12);
  EXPECT_NEAR(a.steps_to_goal.value, 150.0, 1e-12);

  ASSERT_EQ(a.classes.size(), 3u);
  const ClassAggregate& adult = a.classes[size_t(a.ClassIndex("adult"))];
  EXPECT_EQ(adult.episodes_present, 4);
  EXPECT_NEAR(adult.min_dist_m.value, (1.0 + 2.0 + 0.5 + 3.1) / 4, 1e-12);
  EXPECT_NEAR(adult.zone_own_s.value, (1.0 + 0 + 3.0 + 0) / 4, 1e-12);  // static hs
  EXPECT_NEAR(adult.zone.human_dynamic_s.value, (2.0 + 0 + 3.0 + 0) / 4, 1e-12);
  EXPECT_NEAR(adult.zone.any_static_s.value, (0.5 + 0 + 1.0 + 0) / 4, 1e-12);
  EXPECT_NEAR(adult.zone.any_dynamic_s.value, (1.5 + 0 + 1.0 + 0) / 4, 1e-12);
  EXPECT_NEAR(adult.closer_rate.value, 0.5, 1e-12);
  // The child is absent from episodes 1 and 3: its means use 2 and 4 only.
  const ClassAggregate& child = a.classes[size_t(a.ClassIndex("child"))];
  EXPECT_EQ(child.episodes_present, 2);
  EXPECT_NEAR(child.min_dist_m.value, 1.6, 1e-12);
  EXPECT_NEAR(child.zone_own_s.value, 0.3, 1e-12);
  EXPECT_NEAR(child.closer_rate.value, 0.5, 1e-12);
  const ClassAggregate& elder = a.classes[size_t(a.ClassIndex("elder"))];
  EXPECT_EQ(elder.episodes_present, 3);
  EXPECT_NEAR(elder.min_dist_m.value, 3.0, 1e-12);
  EXPECT_NEAR(elder.zone_own_s.value, 0.2 / 3, 1e-12);
  EXPECT_EQ(elder.min_dists_m.size(), 3u);

  // d_avg / t_avg: the mean over the three class means (Table I).
  EXPECT_NEAR(a.d_avg_m.value, (1.65 + 1.6 + 3.0) / 3, 1e-12);
  EXPECT_NEAR(a.t_avg_s.value, (1.0 + 0.3 + 0.2 / 3) / 3, 1e-12);
  EXPECT_LE(a.d_avg_m.lo, a.d_avg_m.value);
  EXPECT_GE(a.d_avg_m.hi, a.d_avg_m.value);
  EXPECT_NEAR(a.t_avg_any_static_s, (0.375 + 0.3 + 0.0) / 3, 1e-12);
}

TEST(Aggregator, DynamicVariantUsesDynamicHumanSteps) {
  AggregateConfig cfg;
  cfg.variant = "dz";
  Aggregator agg(cfg);
  for (const EpisodeResult& r : HandEpisodes()) agg.Add(r);
  const AggregateResult a = agg.Compute();
  EXPECT_EQ(a.own_zone, ZoneKind::kDynamic);
  // adult hd: 2.0, 0, 3.0, 0 s; child 0.8, 0; elder 0.4, 0, 0.
  EXPECT_NEAR(a.classes[0].zone_own_s.value, 1.25, 1e-12);
  EXPECT_NEAR(a.t_avg_s.value, (1.25 + 0.4 + 0.4 / 3) / 3, 1e-12);
}

TEST(Outputs, JsonRoundTripAndFormatCheck) {
  AggregateConfig cfg;
  cfg.label = "ours-sz";
  cfg.variant = "sz";
  cfg.set_name = "benchmark-7";
  Aggregator agg(cfg);
  for (const EpisodeResult& r : HandEpisodes()) agg.Add(r);
  const AggregateResult a = agg.Compute();
  const std::string text = AggregateJson(a);
  JsonValue j;
  ASSERT_TRUE(ParseJson(text, &j).ok()) << text;
  AggregateResult b;
  ASSERT_TRUE(AggregateFromJson(j, "mem", &b).ok());
  EXPECT_EQ(b.config.label, "ours-sz");
  EXPECT_EQ(b.config.set_name, "benchmark-7");
  EXPECT_EQ(b.complete, 4);
  EXPECT_EQ(b.success, 2);
  EXPECT_NEAR(b.success_rate.lo, a.success_rate.lo, 1e-9);
  EXPECT_NEAR(b.d_avg_m.value, a.d_avg_m.value, 1e-9);
  ASSERT_EQ(b.classes.size(), 3u);
  EXPECT_NEAR(b.classes[1].min_dist_m.value, 1.6, 1e-9);
  EXPECT_EQ(b.classes[2].min_dists_m.size(), 3u);

  JsonValue wrong;
  ASSERT_TRUE(ParseJson("{\"format\": \"other/9\"}", &wrong).ok());
  const Status st = AggregateFromJson(wrong, "x.json", &b);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("x.json"), std::string::npos);
  EXPECT_NE(st.message().find("format"), std::string::npos);
}

TEST(Outputs, MarkdownHasPaperRowsBesideOurs) {
  AggregateConfig cfg;
  cfg.label = "ours-raw";
  cfg.variant = "raw";
  Aggregator agg(cfg);
  for (const EpisodeResult& r : HandEpisodes()) agg.Add(r);
  const std::string md = TableOneMarkdown({agg.Compute()});
  const size_t paper = md.find("| raw DRL (paper) | 17.45 | 14.84 | 26.25 | 70.75 | 1.49 |");
  const size_t ours = md.find(
      "| ours-raw | 15.00 | 10.00 | 25.00 | 50.00 | 1.65 | 1.60 | 3.00 | 2.08 | 1.00 | "
      "0.30 | 0.07 | 0.46 |");
  ASSERT_NE(paper, std::string::npos) << md;
  ASSERT_NE(ours, std::string::npos) << md;
  EXPECT_LT(paper, ours);
  EXPECT_LT(ours, md.find("SZDRL (paper)"));  // ours directly below its paper row
  EXPECT_NE(md.find("sim seconds"), std::string::npos);
  EXPECT_NE(md.find("share of runs"), std::string::npos);
  // Without the paper.
  EXPECT_EQ(TableOneMarkdown({agg.Compute()}, false).find("(paper)"), std::string::npos);
}

TEST(Outputs, EpisodeCsvRows) {
  std::vector<EpisodeResult> eps = HandEpisodes();
  eps[1].classes[1].start_dist_m = 4.5;  // episode 2's child at the start and at the end
  eps[1].classes[1].end_dist_m = 2.25;
  const std::string csv = EpisodesCsv(eps);
  std::vector<std::string> lines;
  size_t p = 0;
  while (p < csv.size()) {
    const size_t e = csv.find('\n', p);
    lines.push_back(csv.substr(p, e - p));
    p = e + 1;
  }
  ASSERT_EQ(lines.size(), 6u);
  EXPECT_EQ(lines[0].rfind("server,env,episode,seed,scenario,outcome,complete", 0), 0u);
  EXPECT_NE(lines[0].find("child_count,child_min_dist_m,child_start_dist_m,child_end_dist_m,"),
            std::string::npos);
  // Episode 2: success, 200 steps, 20 s; child present at 1.2 m.
  EXPECT_EQ(lines[2].rfind("srv,0,2,1002,,success,1,,200,20,12,", 0), 0u) << lines[2];
  EXPECT_NE(lines[2].find(",1,1.2,4.5,2.25,0.6,0.8,0.6,0.8,1"), std::string::npos) << lines[2];
  // Episode 1: child absent: empty cells (the adult's unknown start and end too).
  EXPECT_NE(lines[1].find(",1,1,,,1,2,0.5,1.5,1,0,,,,,,,,,"), std::string::npos) << lines[1];

  // The episode lines keep the start and end distances (NaN stays unknown).
  JsonValue line;
  ASSERT_TRUE(ParseJson(EpisodeJsonLine(eps[1]), &line).ok());
  EpisodeResult back;
  ASSERT_TRUE(EpisodeFromJson(line, &back).ok());
  EXPECT_DOUBLE_EQ(back.classes[1].start_dist_m, 4.5);
  EXPECT_DOUBLE_EQ(back.classes[1].end_dist_m, 2.25);
  EXPECT_TRUE(std::isnan(back.classes[0].start_dist_m));
  EXPECT_NE(lines[5].find("aborted,0,server lost"), std::string::npos) << lines[5];
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Collision episodes with their attribution, for the aggregate's counts.
std::vector<EpisodeResult> CollisionEpisodes() {
  std::vector<EpisodeResult> eps = HandEpisodes();
  auto hit = [](EpisodeResult r, CollisionObject with, int cls, double robot, double human) {
    r.outcome = Outcome::kCollision;
    r.collision.with = with;
    r.collision.class_index = cls;
    r.collision.robot_closing_mps = robot;
    r.collision.human_closing_mps = human;
    r.collision.robot_speed_mps = 0.6;
    return r;
  };
  eps[2] = hit(eps[2], CollisionObject::kHuman, 0, -0.3, 0.7);       // adult from behind
  eps.push_back(hit(eps[0], CollisionObject::kHuman, 2, 0.6, 0.0));  // into an elder
  eps.back().key.episode = 6;
  eps.push_back(hit(eps[0], CollisionObject::kHuman, 0, 0.5, 0.1));  // into an adult
  eps.back().key.episode = 7;
  eps.push_back(hit(eps[0], CollisionObject::kStatic, -1, kNaN, kNaN));
  eps.back().key.episode = 8;
  EpisodeResult lost = hit(eps[0], CollisionObject::kHuman, 1, 0.0, 0.5);
  lost.complete = false;  // incomplete: not counted
  lost.key.episode = 9;
  eps.push_back(lost);
  return eps;
}

TEST(Outputs, CollisionsByObjectAndDriverCountedWrittenAndReadBack) {
  AggregateConfig cfg;
  cfg.label = "ours-dz";
  cfg.variant = "dz";
  Aggregator agg(cfg);
  for (const EpisodeResult& r : CollisionEpisodes()) agg.Add(r);
  const AggregateResult a = agg.Compute();
  EXPECT_EQ(a.collision, 4);
  EXPECT_EQ(a.collisions_human, 3);
  EXPECT_EQ(a.collisions_static, 1);
  EXPECT_EQ(a.collisions_pedestrian_driven, 1);
  ASSERT_EQ(a.classes.size(), 3u);
  EXPECT_EQ(a.classes[0].collisions, 2);
  EXPECT_EQ(a.classes[0].collisions_pedestrian_driven, 1);
  EXPECT_EQ(a.classes[1].collisions, 0);  // the incomplete one
  EXPECT_EQ(a.classes[2].collisions, 1);
  EXPECT_EQ(a.classes[2].collisions_pedestrian_driven, 0);

  const std::string md = TableOneMarkdown({a});
  EXPECT_NE(md.find("| ours-dz | 4 | 1 | 2 (1) | 0 (0) | 1 (0) | 1 of 3 |"), std::string::npos)
      << md;

  JsonValue j;
  ASSERT_TRUE(ParseJson(AggregateJson(a), &j).ok());
  AggregateResult b;
  ASSERT_TRUE(AggregateFromJson(j, "mem", &b).ok());
  EXPECT_EQ(b.collisions_human, 3);
  EXPECT_EQ(b.collisions_static, 1);
  EXPECT_EQ(b.collisions_pedestrian_driven, 1);
  EXPECT_EQ(b.classes[0].collisions, 2);
  EXPECT_EQ(b.classes[0].collisions_pedestrian_driven, 1);

  // Episode lines keep the attribution; the aggregate of the reloaded
  // episodes counts the same.
  for (const EpisodeResult& r : CollisionEpisodes()) {
    JsonValue line;
    ASSERT_TRUE(ParseJson(EpisodeJsonLine(r), &line).ok());
    EpisodeResult back;
    ASSERT_TRUE(EpisodeFromJson(line, &back).ok());
    EXPECT_EQ(back.collision.with, r.collision.with);
    EXPECT_EQ(back.collision.class_index, r.collision.class_index);
    EXPECT_EQ(back.collision.pedestrian_driven(), r.collision.pedestrian_driven());
  }
  JsonValue bad;
  ASSERT_TRUE(ParseJson("{\"server\": \"s\", \"episode\": 1, \"outcome\": \"collision\", "
                        "\"collision\": {\"with\": \"bicycle\"}}",
                        &bad)
                  .ok());
  EpisodeResult r;
  EXPECT_FALSE(EpisodeFromJson(bad, &r).ok());

  // The CSV names what was hit.
  const std::string csv = EpisodesCsv(CollisionEpisodes());
  EXPECT_NE(csv.find("collision_with,collision_class,robot_closing_mps"), std::string::npos);
  EXPECT_NE(csv.find(",human,adult,-0.3,0.7,0.6,1,"), std::string::npos) << csv;
  EXPECT_NE(csv.find(",human,elder,0.6,0,0.6,0,"), std::string::npos) << csv;
  EXPECT_NE(csv.find(",static,,,,0.6,,"), std::string::npos) << csv;
}

TEST(Aggregator, PathEfficiencyAndSplOverTheStraightStartGoalDistance) {
  std::vector<EpisodeResult> eps = HandEpisodes();
  eps[0].start_goal_m = 6.0;   // success, path 8: efficiency 0.75
  eps[1].start_goal_m = 12.5;  // success, path 12 (ends within the goal radius): 1
  eps[2].start_goal_m = 2.0;   // collision: SPL 0
  eps[3].start_goal_m = 15.0;  // timeout: SPL 0
  eps[4].start_goal_m = 1.0;   // incomplete: nowhere
  Aggregator agg;
  for (const EpisodeResult& r : eps) agg.Add(r);
  AggregateResult a = agg.Compute();
  EXPECT_EQ(a.path_efficiency.n, 2);
  EXPECT_NEAR(a.path_efficiency.value, (0.75 + 1.0) / 2, 1e-12);
  EXPECT_EQ(a.spl.n, 4);
  EXPECT_NEAR(a.spl.value, (0.75 + 1.0) / 4, 1e-12);
  EXPECT_NE(TableOneMarkdown({a}).find("| 0.438 ["), std::string::npos) << TableOneMarkdown({a});
  JsonValue j;
  ASSERT_TRUE(ParseJson(AggregateJson(a), &j).ok());
  AggregateResult b;
  ASSERT_TRUE(AggregateFromJson(j, "mem", &b).ok());
  EXPECT_NEAR(b.spl.value, a.spl.value, 1e-12);
  EXPECT_NEAR(b.path_efficiency.value, a.path_efficiency.value, 1e-12);
  // An episode line keeps the distance.
  JsonValue line;
  ASSERT_TRUE(ParseJson(EpisodeJsonLine(eps[0]), &line).ok());
  EpisodeResult back;
  ASSERT_TRUE(EpisodeFromJson(line, &back).ok());
  EXPECT_EQ(back.start_goal_m, 6.0);
  // Unknown distances (older episode lines) leave the episode out.
  eps[1].start_goal_m = std::numeric_limits<double>::quiet_NaN();
  Aggregator agg2;
  for (const EpisodeResult& r : eps) agg2.Add(r);
  a = agg2.Compute();
  EXPECT_EQ(a.spl.n, 3);
  EXPECT_NEAR(a.spl.value, 0.75 / 3, 1e-12);
}

TEST(Outputs, EpisodeLinesRoundTripAndTruncatedTail) {
  const std::string path = std::string(NAVSAFE_BINARY_DIR) + "/eval_episode_lines_test.jsonl";
  std::remove(path.c_str());
  std::vector<EpisodeResult> eps = HandEpisodes();
  eps[0].seed = 0x8000000000000123ull;  // an evaluation-stream seed: > 2^53
  std::string text;
  for (const EpisodeResult& r : eps) text += EpisodeJsonLine(r);
  text += "{\"server\": \"srv\", \"env\": 0, \"epis";  // crash mid-write
  ASSERT_TRUE(WriteTextFile(path, text).ok());
  std::vector<EpisodeResult> back;
  int64_t bad = 0;
  ASSERT_TRUE(LoadEpisodeLines(path, &back, &bad).ok());
  EXPECT_EQ(bad, 1);
  ASSERT_EQ(back.size(), 5u);
  EXPECT_EQ(back[0].seed, 0x8000000000000123ull);
  EXPECT_EQ(back[1].outcome, Outcome::kSuccess);
  EXPECT_NEAR(back[1].time_s, 20.0, 1e-12);
  EXPECT_TRUE(back[1].classes[1].present);
  EXPECT_EQ(back[1].classes[1].human_steps_dynamic, 8);
  EXPECT_FALSE(back[4].complete);
  // The same aggregate from the reloaded episodes.
  Aggregator a1, a2;
  for (const auto& r : eps) a1.Add(r);
  for (const auto& r : back) a2.Add(r);
  EXPECT_NEAR(a1.Compute().d_avg_m.value, a2.Compute().d_avg_m.value, 1e-9);
  std::remove(path.c_str());
}

TEST(Json, TolerantParser) {
  JsonValue j;
  ASSERT_TRUE(ParseJson("{\"a\": NaN, \"b\": -Infinity, \"s\": \"x\\u00e9\\n\", \"n\": null, "
                        "\"arr\": [1, 2.5e1, true]}",
                        &j)
                  .ok());
  EXPECT_TRUE(std::isnan(j.NumberOr("a", 0)));
  EXPECT_TRUE(std::isinf(j.NumberOr("b", 0)));
  EXPECT_EQ(j.StringOr("s", ""), "x\xc3\xa9\n");
  EXPECT_EQ(j.NumberOr("n", 7.0), 7.0);
  EXPECT_EQ(j.Find("arr")->array()[1].number(), 25.0);
  const Status st = ParseJson("{\"a\": [1, 2}", &j);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("offset"), std::string::npos);
  EXPECT_FALSE(ParseJson("{} x", &j).ok());
  std::string deep(200, '[');
  EXPECT_FALSE(ParseJson(deep, &j).ok());
}

}  // namespace
}  // namespace eval
}  // namespace navsafe

namespace navsafe {
namespace eval {
namespace {

EpisodeResult OneClass(uint64_t seed, int cls, double d, bool complete = true) {
  EpisodeResult r;
  r.seed = seed;
  r.complete = complete;
  r.outcome = Outcome::kSuccess;
  r.class_names = {"adult", "child", "elder"};
  r.classes.resize(3);
  r.classes[cls].present = true;
  r.classes[cls].count = 1;
  r.classes[cls].min_dist_m = d;
  return r;
}

TEST(PairedGapTest, GapsArePairedBySeedAndSkipIncompleteGroups) {
  // Seed 1: adult 1.0, elder 1.6 (gap 0.6); seed 2: adult 2.0, elder 2.2
  // (gap 0.2); seed 3: the elder episode is incomplete, so no elder gap.
  // Child only in seed 1 (1.3): child − adult = 0.3 from one group.
  std::vector<EpisodeResult> eps = {OneClass(1, 0, 1.0),
                                    OneClass(1, 2, 1.6),
                                    OneClass(1, 1, 1.3),
                                    OneClass(2, 0, 2.0),
                                    OneClass(2, 2, 2.2),
                                    OneClass(3, 0, 5.0),
                                    OneClass(3, 2, 9.0, /*complete=*/false)};
  const auto gaps = PairedClassGaps(eps);
  ASSERT_EQ(gaps.size(), 3u);  // child−adult, elder−adult, elder−child
  const PairedGap* ea = nullptr;
  for (const auto& g : gaps) {
    if (g.a == "elder" && g.b == "adult") ea = &g;
  }
  ASSERT_NE(ea, nullptr);
  EXPECT_EQ(ea->gap_m.n, 2);
  EXPECT_NEAR(ea->gap_m.value, 0.4, 1e-12);
  // t interval with df 1: 0.4 ± 12.706 · s/√2, s = 0.2828.
  EXPECT_NEAR(ea->gap_m.hi - ea->gap_m.value, 12.7062 * 0.28284271 / std::sqrt(2.0), 1e-3);
  for (const auto& g : gaps) {
    if (g.a == "child" && g.b == "adult") {
      EXPECT_EQ(g.gap_m.n, 1);
      EXPECT_NEAR(g.gap_m.value, 0.3, 1e-12);
    }
  }
  // Two episodes of one class in a group (the gap set): their mean counts.
  std::vector<EpisodeResult> two = {OneClass(7, 0, 1.0), OneClass(7, 0, 2.0), OneClass(7, 2, 2.5)};
  const auto g2 = PairedClassGaps(two);
  ASSERT_EQ(g2.size(), 1u);
  EXPECT_NEAR(g2[0].gap_m.value, 1.0, 1e-12);
  const std::string md = PairedGapsMarkdown({{"dz", gaps}});
  EXPECT_NE(md.find("| dz | d_elder − d_adult | 2 | 0.400 |"), std::string::npos) << md;
}

TEST(ShuffleEffectTest, TheGeometryCancelsAndWhatTheClassesChangeRemains) {
  // True classes: seed 1 adult 1.0 / elder 1.6, seed 2 adult 2.0 / elder
  // 2.4, seed 3 adult 1.0 / elder 1.2. Shuffled: seed 1 adult 1.1 / elder
  // 1.3, seed 2 adult 2.0 / elder 2.2, seed 3 missing (no pair), seed 4
  // only shuffled. True gaps over seeds 1–2: 0.6, 0.4; shuffled 0.2, 0.2;
  // effects 0.4, 0.2.
  const std::vector<EpisodeResult> truth = {OneClass(1, 0, 1.0), OneClass(1, 2, 1.6),
                                            OneClass(2, 0, 2.0), OneClass(2, 2, 2.4),
                                            OneClass(3, 0, 1.0), OneClass(3, 2, 1.2)};
  const std::vector<EpisodeResult> shuffled = {OneClass(1, 0, 1.1), OneClass(1, 2, 1.3),
                                               OneClass(2, 0, 2.0), OneClass(2, 2, 2.2),
                                               OneClass(4, 0, 1.0), OneClass(4, 2, 3.0)};
  const auto eff = PairedShuffleEffects(truth, shuffled);
  ASSERT_EQ(eff.size(), 1u);  // no child anywhere: only elder − adult
  EXPECT_EQ(eff[0].a, "elder");
  EXPECT_EQ(eff[0].b, "adult");
  EXPECT_EQ(eff[0].effect_m.n, 2);
  EXPECT_NEAR(eff[0].truth_m.value, 0.5, 1e-12);
  EXPECT_NEAR(eff[0].shuffled_m.value, 0.2, 1e-12);
  EXPECT_NEAR(eff[0].effect_m.value, 0.3, 1e-12);
  // Paired, the interval is the one of the per-seed differences (0.4, 0.2),
  // not of the two means apart: s = 0.1414, df 1.
  EXPECT_NEAR(eff[0].effect_m.hi - eff[0].effect_m.value, 12.7062 * 0.14142136 / std::sqrt(2.0),
              1e-3);
  const std::string md = ShuffleEffectsMarkdown({{"dz", eff}});
  EXPECT_NE(md.find("| dz | d_elder − d_adult | 2 | 0.500 | 0.200 | 0.300 |"), std::string::npos)
      << md;
  EXPECT_NE(md.find("| 60 % |"), std::string::npos) << md;  // 0.3 of 0.5 removed

  // A gap the geometry alone makes is the same in both views: no effect.
  const auto none = PairedShuffleEffects(truth, truth);
  ASSERT_EQ(none.size(), 1u);
  EXPECT_EQ(none[0].effect_m.n, 3);
  EXPECT_NEAR(none[0].effect_m.value, 0.0, 1e-12);
  EXPECT_NEAR(none[0].truth_m.value, none[0].shuffled_m.value, 1e-12);
  // No seed in common: nothing to pair.
  EXPECT_TRUE(PairedShuffleEffects(truth, {OneClass(9, 0, 1.0), OneClass(9, 2, 2.0)}).empty());
}

TEST(SemanticExcessTest, ExcessOverTheBaselineAndTheShareTheShuffleRemoves) {
  // Truth: seeds 1, 2 elder − adult gaps 0.6, 0.4 (seed 3 has no baseline).
  // Baseline (class-blind): 0.1, 0.1. Shuffled: 0.2, 0.2. Excess 0.5, 0.3
  // (mean 0.4); removed 0.4, 0.2 (mean 0.3); share 0.3 / 0.4 = 0.75.
  const std::vector<EpisodeResult> truth = {OneClass(1, 0, 1.0), OneClass(1, 2, 1.6),
                                            OneClass(2, 0, 2.0), OneClass(2, 2, 2.4),
                                            OneClass(3, 0, 1.0), OneClass(3, 2, 1.2)};
  const std::vector<EpisodeResult> shuffled = {OneClass(1, 0, 1.1), OneClass(1, 2, 1.3),
                                               OneClass(2, 0, 2.0), OneClass(2, 2, 2.2),
                                               OneClass(3, 0, 1.0), OneClass(3, 2, 1.1)};
  const std::vector<EpisodeResult> baseline = {OneClass(1, 0, 1.0), OneClass(1, 2, 1.1),
                                               OneClass(2, 0, 2.0), OneClass(2, 2, 2.1)};
  const auto ex = PairedSemanticExcess(truth, shuffled, baseline);
  ASSERT_EQ(ex.size(), 1u);
  EXPECT_EQ(ex[0].a, "elder");
  EXPECT_EQ(ex[0].b, "adult");
  EXPECT_EQ(ex[0].excess_m.n, 2);
  EXPECT_NEAR(ex[0].truth_m.value, 0.5, 1e-12);
  EXPECT_NEAR(ex[0].baseline_m.value, 0.1, 1e-12);
  EXPECT_NEAR(ex[0].excess_m.value, 0.4, 1e-12);
  EXPECT_NEAR(ex[0].shuffled_m.value, 0.2, 1e-12);
  EXPECT_NEAR(ex[0].removed_m.value, 0.3, 1e-12);
  EXPECT_NEAR(ex[0].removed_share, 0.75, 1e-12);
  // Paired per seed: the interval is the one of the differences (0.5, 0.3).
  EXPECT_NEAR(ex[0].excess_m.hi - ex[0].excess_m.value, 12.7062 * 0.14142136 / std::sqrt(2.0),
              1e-3);
  const std::string md = SemanticExcessMarkdown({{"dz", ex}});
  EXPECT_NE(md.find("| dz | d_elder − d_adult | 2 | 0.500 | 0.100 | 0.400 |"), std::string::npos)
      << md;
  EXPECT_NE(md.find("| 0.200 | 0.75 |"), std::string::npos) << md;

  // Without a shuffled view: the excess alone, no share.
  const auto plain = PairedSemanticExcess(truth, {}, baseline);
  ASSERT_EQ(plain.size(), 1u);
  EXPECT_NEAR(plain[0].excess_m.value, 0.4, 1e-12);
  EXPECT_EQ(plain[0].shuffled_m.n, 0);
  EXPECT_TRUE(std::isnan(plain[0].removed_share));
  EXPECT_NE(SemanticExcessMarkdown({{"dz", plain}}).find("| – | – |"), std::string::npos);
  // An excess below 5 cm has no share.
  const std::vector<EpisodeResult> close = {OneClass(1, 0, 1.0), OneClass(1, 2, 1.13),
                                            OneClass(2, 0, 2.0), OneClass(2, 2, 2.13)};
  const auto tiny = PairedSemanticExcess(close, shuffled, baseline);
  ASSERT_EQ(tiny.size(), 1u);
  EXPECT_NEAR(tiny[0].excess_m.value, 0.03, 1e-9);
  EXPECT_TRUE(std::isnan(tiny[0].removed_share));
  // A planner no different from the baseline: no excess, no share.
  const auto same = PairedSemanticExcess(baseline, shuffled, baseline);
  ASSERT_EQ(same.size(), 1u);
  EXPECT_NEAR(same[0].excess_m.value, 0.0, 1e-12);
  EXPECT_TRUE(std::isnan(same[0].removed_share));
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
