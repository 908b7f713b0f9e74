// The HTML report: tracks from real records (the six qualitative scenarios,
// written by the common RecordWriter), tolerant training-log parsing, and
// the page's structure (self-contained, one SVG per plot, the paper's rows,
// the "share of runs" wording).
#include "navsafe/evaluator/report.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>

#include "eval_test_util.h"
#include "navsafe/evaluator/env_adapter.h"
#include "navsafe/evaluator/record_replay.h"

namespace navsafe {
namespace eval {
namespace {

size_t Count(const std::string& s, const std::string& sub) {
  size_t n = 0;
  for (size_t p = s.find(sub); p != std::string::npos; p = s.find(sub, p + 1)) ++n;
  return n;
}

TEST(TrainingLog, TolerantOfExtraMissingAndBrokenFields) {
  const std::string text =
      "{\"step\": 1000, \"success_rate\": 0.1, \"collision_rate\": 0.5, \"mean_reward\": -2.0, "
      "\"lr\": 3e-4}\n"
      "\n"
      "{\"step\": 2000, \"success_rate\": 0.2, \"mean_reward\": NaN}\n"
      "not json at all\n"
      "{\"env_steps\": 3000, \"success_rate\": 0.4, \"collision_rate\": 0.3, \"mean_reward\": "
      "-1.0, \"extra\": {\"nested\": [1, 2]}}\n"
      "{\"step\": 4000, \"success_rate\": 0.5";  // truncated last line
  int64_t bad = 0;
  const TrainingCurve c = ParseTrainingLog(text, "dz", &bad);
  EXPECT_EQ(bad, 2);
  ASSERT_EQ(c.step.size(), 3u);
  EXPECT_EQ(c.step[2], 3000.0);
  EXPECT_EQ(c.success_rate[1], 0.2);
  EXPECT_TRUE(std::isnan(c.collision_rate[1]));
  EXPECT_TRUE(std::isnan(c.mean_return[1]));
  EXPECT_EQ(c.mean_return[2], -1.0);
  EXPECT_EQ(c.label, "dz");
}

// The trainer's own log, as navsafe-agent train writes it ("mean_return"):
// the shipped dz policy's learning curve draws a line in the mean-return
// plot, one point per logged update.
TEST(TrainingLog, TheTrainersLogDrawsTheMeanReturnPlot) {
  const std::string log = testutil::SourcePath("policies/table1/dz.train_log.jsonl");
  TrainingCurve c;
  int64_t bad = -1;
  ASSERT_TRUE(LoadTrainingLog(log, "dz", &c, &bad).ok());
  EXPECT_EQ(bad, 0);
  ASSERT_GT(c.step.size(), 10u);
  size_t finite = 0;
  for (double v : c.mean_return) finite += std::isfinite(v) ? 1 : 0;
  EXPECT_EQ(finite, c.step.size()) << "updates without a mean return";

  ReportInput in;
  in.curves.push_back(c);
  const std::string html = RenderReport(in);
  const size_t at = html.find("aria-label=\"training mean return\"");
  ASSERT_NE(at, std::string::npos);
  const std::string svg = html.substr(at, html.find("</svg>", at) - at);
  EXPECT_NE(svg.find("mean episode return"), std::string::npos);
  const size_t pl = svg.find("<polyline");
  ASSERT_NE(pl, std::string::npos) << "the mean-return plot draws no line";
  const size_t p0 = svg.find("points=\"", pl) + 8;
  const std::string points = svg.substr(p0, svg.find('"', p0) - p0);
  EXPECT_EQ(Count(points, ","), finite);
}

TEST(Report, TracksFromRealRecordsAndPageStructure) {
  auto model = testutil::LoadProfile("table1");
  const std::string dir = ::testing::TempDir();
  const std::string tag = std::to_string(getpid());
  const std::string fast = dir + "/eval_report_fast_" + tag + ".navrec";
  const std::string slow = dir + "/eval_report_slow_" + tag + ".navrec";
  testutil::RecordScenarios(model, testutil::QualitativeScenarioFiles(), 1.0, fast);
  testutil::RecordScenarios(model, testutil::QualitativeScenarioFiles(), 0.5, slow);

  ReportInput in;
  ASSERT_TRUE(LoadTracks(fast, "fast", &in.tracks).ok());
  ASSERT_TRUE(LoadTracks(slow, "slow", &in.tracks).ok());
  ASSERT_EQ(in.tracks.size(), 12u);
  const EpisodeTrack& t0 = in.tracks[0];
  EXPECT_EQ(t0.scenario, "side_3");
  EXPECT_EQ(t0.humans.size(), 3u);
  EXPECT_EQ(t0.humans[0].size(), t0.robot.size());
  EXPECT_NEAR(t0.robot.front().x, 4.0, 1e-5);  // the scenario's start
  EXPECT_NE(t0.outcome, Outcome::kRunning);
  for (const auto& c : model->classes) in.class_zone_m.emplace_back(c.name, c.static_zone_m);

  // Results from the same records.
  for (const auto& [path, label] : {std::make_pair(fast, "fast"), std::make_pair(slow, "slow")}) {
    std::vector<EpisodeResult> eps;
    ASSERT_TRUE(ReplayRecordFile(path, ReplayOptions(), &eps, nullptr).ok());
    AggregateConfig cfg;
    cfg.label = label;
    cfg.variant = std::string(label) == "fast" ? "raw" : "dz";
    Aggregator agg(cfg);
    for (const auto& e : eps) agg.Add(e);
    in.results.push_back(agg.Compute());
  }
  in.curves.push_back(ParseTrainingLog(
      "{\"step\": 0, \"success_rate\": 0.0, \"collision_rate\": 0.6, \"mean_reward\": -3}\n"
      "{\"step\": 50000, \"success_rate\": 0.5, \"collision_rate\": 0.3, \"mean_reward\": -1}\n"
      "{\"step\": 100000, \"success_rate\": 0.8, \"collision_rate\": 0.1, \"mean_reward\": 1}\n",
      "dz", nullptr));

  const std::string html = RenderReport(in);
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  // Self-contained: no external scripts, styles or images.
  EXPECT_EQ(html.find("src=\"http"), std::string::npos);
  EXPECT_EQ(html.find("href=\"http"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  // 6 trajectory plots + 1 bar chart + 3 class histograms + 2 training plots.
  EXPECT_EQ(Count(html, "<svg "), 12u);
  EXPECT_EQ(Count(html, "</svg>"), 12u);
  EXPECT_NE(html.find("aria-label=\"trajectories front_9\""), std::string::npos);
  EXPECT_NE(html.find("raw DRL (paper)"), std::string::npos);
  EXPECT_NE(html.find("share of RUNS"), std::string::npos);
  // Robot markers every 0.5 s: the first side_3 episode of "fast" has
  // ceil(n/5) markers with its label in the tooltip.
  const size_t n = t0.robot.size();
  const std::string fig_end = "</svg>";
  const size_t first_svg_end = html.find(fig_end, html.find("trajectories side_3"));
  const std::string side3 = html.substr(0, first_svg_end);
  EXPECT_EQ(Count(side3, "<title>fast t = "), (n + 4) / 5);
  // Human markers every 1.5 s (15 steps) over the longest episode.
  size_t longest = 0;
  for (const auto& t : in.tracks)
    if (t.scenario == "side_3") longest = std::max(longest, t.robot.size());
  EXPECT_EQ(Count(side3, "<title>adult t = "), (longest + 14) / 15);
  // Collision crosses match the collisions of the tracks.
  int collisions = 0;
  for (const auto& t : in.tracks) collisions += t.outcome == Outcome::kCollision;
  EXPECT_EQ(int(Count(html, ">collision t = ")), collisions);

  const std::string out = dir + "/eval_report_test_" + tag + ".html";
  FILE* f = std::fopen(out.c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fwrite(html.data(), 1, html.size(), f);
  std::fclose(f);
  std::remove(fast.c_str());
  std::remove(slow.c_str());
}

// A result of `label` on `set` with the given success share of 100
// episodes and an adult at `d_adult` m.
AggregateResult SetResult(const std::string& set, const std::string& label, double success,
                          double d_adult) {
  AggregateResult r;
  r.config.set_name = set;
  r.config.label = label;
  r.episodes = r.complete = 100;
  r.success_rate = {success, success - 0.05, success + 0.05, 100};
  r.collision_rate = {1.0 - success, 0, 0, 100};
  ClassAggregate a;
  a.name = "adult";
  a.episodes_present = 100;
  a.min_dist_m = {d_adult, d_adult, d_adult, 100};
  r.classes.push_back(a);
  return r;
}

// Results on several sets: the suite's bars (a bar per planner and set, the
// floor dashed) and table; Table I keeps to the first set.
TEST(Report, SeveralSetsGetTheSuiteFigureAndTable) {
  ReportInput in;
  in.results = {SetResult("crowd-flows", "dz", 0.9, 2.1), SetResult("crowd-flows", "raw", 0.6, 1.8),
                SetResult("crowd-fast", "dz", 0.8, 2.5), SetResult("crowd-fast", "raw", 0.5, 1.5)};
  in.floors = {SetResult("crowd-flows", "straight", 0.15, 0.9)};
  const std::string html = RenderReport(in);
  EXPECT_NE(html.find("<h2>Sets and families</h2>"), std::string::npos);
  EXPECT_NE(html.find("aria-label=\"success per set\""), std::string::npos);
  EXPECT_NE(html.find("<title>dz crowd-fast: 80.0 % of 100 [75.0, 85.0]</title>"),
            std::string::npos);
  EXPECT_EQ(Count(html, "stroke-dasharray=\"7,4\""), 1u);  // flows has a floor, fast none
  const std::string md = SuiteTableMarkdown(in.results, in.floors);
  EXPECT_NE(
      md.find("| crowd-flows | raw | 100 | 60.0 [55.0, 65.0] | 40.0 | 0.0 | 1.80 | – | – | 15.0 |"),
      std::string::npos)
      << md;
  EXPECT_NE(
      md.find("| crowd-fast | dz | 100 | 80.0 [75.0, 85.0] | 20.0 | 0.0 | 2.50 | – | – | – |"),
      std::string::npos)
      << md;
  // Table I: the first set's two planners only.
  const size_t t1 = html.find("<h2>Table I");
  ASSERT_NE(t1, std::string::npos);
  const std::string table_one = html.substr(t1, html.find("<h2>", t1 + 4) - t1);
  EXPECT_NE(table_one.find("crowd-flows"), std::string::npos) << table_one;
  EXPECT_EQ(table_one.find("crowd-fast"), std::string::npos) << table_one;
  // One set: no suite section.
  in.results.resize(2);
  EXPECT_EQ(RenderReport(in).find("Sets and families"), std::string::npos);
}

// Axis ticks from values whose spread is below their resolution (1e20 and
// the next double) or enormous, or not finite: the page renders, bounded.
TEST(Report, TrainingCurvesWithExtremeValuesRender) {
  for (const char* text : {"{\"env_steps\": 1, \"mean_reward\": 1e20}\n"
                           "{\"env_steps\": 2, \"mean_reward\": 1.0000000000000001e20}\n",
                           "{\"env_steps\": 1, \"mean_reward\": -1e300}\n"
                           "{\"env_steps\": 2, \"mean_reward\": 1e300}\n",
                           "{\"env_steps\": 1e300, \"mean_reward\": 1}\n"
                           "{\"env_steps\": 1.0000000000000001e300, \"mean_reward\": 2}\n"}) {
    int64_t bad = 0;
    ReportInput in;
    in.curves.push_back(ParseTrainingLog(text, "x", &bad));
    ASSERT_EQ(in.curves.back().step.size(), 2u) << text;
    const std::string html = RenderReport(in);
    EXPECT_NE(html.find("Training curves"), std::string::npos) << text;
    EXPECT_LT(html.size(), size_t(1) << 20) << text;  // a bounded number of ticks
  }
}

TEST(Report, MissingRecordFileIsAnError) {
  std::vector<EpisodeTrack> t;
  const Status st = LoadTracks("/nonexistent/r.navrec", "x", &t);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("/nonexistent/r.navrec"), std::string::npos);
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
