// The Evaluator session: topics out of order, ends before their last
// samples, lost servers, late and orphan samples, concurrent episodes, and
// a restart that resumes from the persisted records without double counting.
#include "navsafe/evaluator/evaluator.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>

namespace navsafe {
namespace eval {
namespace {

EpisodeInfo Info() {
  EpisodeInfo i;
  i.class_names = {"adult", "child", "elder"};
  i.dt_s = 0.1;
  return i;
}

WorldSample S(int step, double x = 0.0) {
  WorldSample s;
  s.step = step;
  s.robot_pos = Vec2(x + 0.1 * step, 0.0);
  HumanSample h;
  h.class_index = 1;
  h.pos = Vec2(5.0, 1.0);
  h.in_static = step == 2;
  s.humans = {h};
  return s;
}

EpisodeEnd End(Outcome o, int steps) {
  EpisodeEnd e;
  e.outcome = o;
  e.steps = steps;
  return e;
}

std::string TempPath(const std::string& name) {
  return std::string(NAVSAFE_BINARY_DIR) + "/eval_" + name + "_" + std::to_string(getpid()) +
         ".jsonl";
}

TEST(Evaluator, SamplesBeforeStartAndEndBeforeLastSample) {
  Evaluator ev(EvaluatorConfig{});
  ASSERT_TRUE(ev.Open().ok());
  std::vector<EpisodeResult> got;
  ev.SetResultCallback([&got](const EpisodeResult& r) { got.push_back(r); });
  const EpisodeKey k{"srv@1", 0, 7};
  // Samples 2, 0, 1 arrive before the start (and out of order).
  ev.OnSample(k, S(2), 0.0);
  ev.OnSample(k, S(0), 0.0);
  ev.OnSample(k, S(1), 0.0);
  ev.OnEpisodeStart(k, Info(), 0.1);
  ev.OnSample(k, S(3), 0.2);
  ev.OnEpisodeEnd(k, End(Outcome::kSuccess, 4), 0.3);  // before step 4
  EXPECT_TRUE(got.empty());
  EXPECT_EQ(ev.open_episodes(), 1);
  ev.OnSample(k, S(4), 0.35);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_TRUE(got[0].complete) << got[0].incomplete_reason;
  EXPECT_EQ(got[0].outcome, Outcome::kSuccess);
  EXPECT_EQ(got[0].samples, 5);
  EXPECT_NEAR(got[0].path_length_m, 0.4, 1e-12);
  EXPECT_EQ(got[0].classes[1].human_steps_static, 1);
  EXPECT_EQ(ev.open_episodes(), 0);
  // A late duplicate of step 4.
  ev.OnSample(k, S(4), 0.4);
  EXPECT_EQ(ev.counters().rejected.at("late"), 1);
  EXPECT_EQ(ev.Aggregate().rejected_samples, 1);
}

TEST(Evaluator, MissingLastSampleFinalisedIncompleteAfterGrace) {
  EvaluatorConfig cfg;
  cfg.end_grace_s = 1.0;
  Evaluator ev(cfg);
  ASSERT_TRUE(ev.Open().ok());
  const EpisodeKey k{"srv@1", 0, 1};
  ev.OnEpisodeStart(k, Info(), 0.0);
  for (int i = 0; i <= 2; ++i) ev.OnSample(k, S(i), 0.0);
  ev.OnEpisodeEnd(k, End(Outcome::kCollision, 3), 0.5);
  ev.Poll(1.4);
  EXPECT_EQ(ev.open_episodes(), 1);
  ev.Poll(1.6);
  ASSERT_EQ(ev.Episodes().size(), 1u);
  EXPECT_FALSE(ev.Episodes()[0].complete);
  EXPECT_NE(ev.Episodes()[0].incomplete_reason.find("missing tail"), std::string::npos);
  const AggregateResult a = ev.Aggregate();
  EXPECT_EQ(a.incomplete, 1);
  EXPECT_EQ(a.collision, 0);  // not counted as a collision
}

TEST(Evaluator, LostServerAbortsItsOpenEpisodesOnly) {
  Evaluator ev(EvaluatorConfig{});
  ASSERT_TRUE(ev.Open().ok());
  const EpisodeKey a{"a@1", 0, 1}, a2{"a@1", 1, 1}, b{"b@1", 0, 1};
  for (const EpisodeKey& k : {a, a2, b}) {
    ev.OnEpisodeStart(k, Info(), 0.0);
    ev.OnSample(k, S(0), 0.0);
    ev.OnSample(k, S(1), 0.0);
  }
  ev.OnServerLost("a@", "server a lost (heartbeat)", 1.0);
  EXPECT_EQ(ev.open_episodes(), 1);
  ev.OnEpisodeEnd(b, End(Outcome::kTimeout, 1), 1.0);
  const auto eps = ev.Episodes();
  ASSERT_EQ(eps.size(), 3u);
  int aborted = 0;
  for (const auto& r : eps)
    if (r.key.server == "a@1") {
      EXPECT_FALSE(r.complete);
      EXPECT_EQ(r.outcome, Outcome::kAborted);
      EXPECT_EQ(r.incomplete_reason, "server a lost (heartbeat)");
      ++aborted;
    } else {
      EXPECT_TRUE(r.complete);
    }
  EXPECT_EQ(aborted, 2);
  const AggregateResult ag = ev.Aggregate();
  EXPECT_EQ(ag.complete, 1);
  EXPECT_EQ(ag.incomplete, 2);
  EXPECT_EQ(ag.success + ag.collision, 0);
  // The server's late samples and end are dropped, not resurrected.
  ev.OnSample(a, S(2), 2.0);
  ev.OnEpisodeEnd(a, End(Outcome::kSuccess, 2), 2.0);
  EXPECT_EQ(ev.Episodes().size(), 3u);
}

TEST(Evaluator, OrphansExpireAndUnknownEndsAreIgnored) {
  EvaluatorConfig cfg;
  cfg.orphan_ttl_s = 2.0;
  Evaluator ev(cfg);
  ASSERT_TRUE(ev.Open().ok());
  const EpisodeKey k{"s@1", 3, 9};
  ev.OnSample(k, S(5), 0.0);
  ev.OnSample(k, S(6), 0.5);
  ev.OnEpisodeEnd({"s@1", 4, 2}, End(Outcome::kSuccess, 10), 0.5);
  ev.Poll(1.0);
  EXPECT_EQ(ev.open_episodes(), 1);
  ev.Poll(2.5);
  EXPECT_EQ(ev.open_episodes(), 0);
  EXPECT_EQ(ev.counters().rejected.at("unknown_episode"), 2);
  EXPECT_EQ(ev.counters().rejected.at("event_end_of_unknown_episode"), 1);
  EXPECT_TRUE(ev.Episodes().empty());
}

TEST(Evaluator, ConcurrentEpisodesInterleaved) {
  Evaluator ev(EvaluatorConfig{});
  ASSERT_TRUE(ev.Open().ok());
  std::vector<EpisodeKey> keys;
  for (uint32_t env = 0; env < 4; ++env) keys.push_back({"s@1", env, 100 + env});
  for (const auto& k : keys) ev.OnEpisodeStart(k, Info(), 0.0);
  for (int step = 0; step <= 10; ++step)
    for (size_t i = 0; i < keys.size(); ++i)
      if (step <= int(5 + i)) ev.OnSample(keys[i], S(step, double(i)), 0.0);
  for (size_t i = 0; i < keys.size(); ++i)
    ev.OnEpisodeEnd(keys[i], End(i % 2 ? Outcome::kSuccess : Outcome::kTimeout, int(5 + i)), 0.0);
  const AggregateResult a = ev.Aggregate();
  EXPECT_EQ(a.complete, 4);
  EXPECT_EQ(a.success, 2);
  EXPECT_NEAR(a.steps_to_goal.value, (6.0 + 8.0) / 2, 1e-12);
}

TEST(Evaluator, RestartResumesWithoutDoubleCounting) {
  const std::string path = TempPath("resume");
  std::remove(path.c_str());
  EvaluatorConfig cfg;
  cfg.persist_path = path;
  const EpisodeKey k1{"s@1", 0, 1}, k2{"s@1", 0, 2}, k3{"s@1", 0, 3};
  {
    Evaluator a(cfg);
    ASSERT_TRUE(a.Open().ok());
    for (const auto& k : {k1, k2}) {
      a.OnEpisodeStart(k, Info(), 0.0);
      for (int i = 0; i <= 3; ++i) a.OnSample(k, S(i), 0.0);
      a.OnEpisodeEnd(k, End(k.episode == 1 ? Outcome::kSuccess : Outcome::kCollision, 3), 0.0);
    }
    // k3 is open when the evaluator "crashes".
    a.OnEpisodeStart(k3, Info(), 0.0);
    a.OnSample(k3, S(0), 0.0);
  }
  Evaluator b(cfg);
  ASSERT_TRUE(b.Open().ok());
  EXPECT_EQ(b.counters().resumed_episodes, 2);
  // The server's TRANSIENT_LOCAL history replays the last events to the new
  // reader: finalised episodes are recognised and dropped.
  b.OnEpisodeStart(k1, Info(), 1.0);
  b.OnEpisodeEnd(k1, End(Outcome::kSuccess, 3), 1.0);
  b.OnEpisodeEnd(k2, End(Outcome::kCollision, 3), 1.0);
  // k3 continues mid-episode: its head is missing -> incomplete, not counted.
  b.OnEpisodeStart(k3, Info(), 1.0);
  b.OnSample(k3, S(1), 1.0);
  b.OnSample(k3, S(2), 1.0);
  b.OnEpisodeEnd(k3, End(Outcome::kSuccess, 2), 1.0);
  const AggregateResult ag = b.Aggregate();
  EXPECT_EQ(ag.episodes, 3);
  EXPECT_EQ(ag.complete, 2);
  EXPECT_EQ(ag.success, 1);
  EXPECT_EQ(ag.collision, 1);
  EXPECT_EQ(b.counters().rejected.at("event_start_of_finalised_episode"), 1);
  EXPECT_EQ(b.counters().rejected.at("event_end_of_finalised_episode"), 2);
  // The file holds each episode exactly once.
  std::ifstream in(path);
  int lines = 0;
  std::string line;
  while (std::getline(in, line)) lines += !line.empty();
  EXPECT_EQ(lines, 3);
  // A third start reads the same three episodes.
  Evaluator c(cfg);
  ASSERT_TRUE(c.Open().ok());
  EXPECT_EQ(c.Aggregate().episodes, 3);
  std::remove(path.c_str());
}

TEST(Evaluator, MonitorSeesResumedAndNewEpisodes) {
  MonitorConfig mc;
  MonitorState mon(mc);
  Evaluator ev(EvaluatorConfig{});
  ASSERT_TRUE(ev.Open().ok());
  ev.SetMonitor(&mon);
  const EpisodeKey k{"s@1", 0, 1};
  ev.OnEpisodeStart(k, Info(), 0.0);
  ev.OnSample(k, S(0), 0.0);
  WorldSample bad = S(1);
  bad.humans[0].class_index = 9;
  ev.OnSample(k, bad, 0.0);
  ev.OnSample(k, S(1), 0.0);
  ev.OnEpisodeEnd(k, End(Outcome::kSuccess, 1), 0.0);
  const std::string t = mon.PrometheusText();
  EXPECT_NE(t.find("navsafe_eval_episodes_total{outcome=\"success\"} 1"), std::string::npos);
  EXPECT_NE(t.find("navsafe_eval_rejected_samples_total{server=\"s@1\",reason=\"malformed\"} 1"),
            std::string::npos);
  EXPECT_NE(t.find("navsafe_eval_samples_total{server=\"s@1\"} 2"), std::string::npos);
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
