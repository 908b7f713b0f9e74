// MonitorState without HTTP: Prometheus text, steps/s per server with an
// injected clock, rolling rates, rejected samples, the scene JSON.
#include "navsafe/evaluator/monitor.h"

#include <gtest/gtest.h>

#include "navsafe/evaluator/json.h"

namespace navsafe {
namespace eval {
namespace {

EpisodeResult Ep(uint64_t id, Outcome o, bool complete, double adult_min, int64_t hs) {
  EpisodeResult r;
  r.key = {"s1", 0, id};
  r.outcome = o;
  r.complete = complete;
  r.dt_s = 0.1;
  r.class_names = {"adult", "child"};
  r.classes.resize(2);
  r.classes[0].present = true;
  r.classes[0].min_dist_m = adult_min;
  r.classes[0].human_steps_static = hs;
  r.classes[0].any_steps_static = hs / 2;
  return r;
}

bool HasLine(const std::string& text, const std::string& line) {
  return text.find("\n" + line + "\n") != std::string::npos || text.rfind(line + "\n", 0) == 0;
}

TEST(MonitorState, PrometheusTextHandValues) {
  double now = 100.0;
  MonitorConfig cfg;
  cfg.now = [&now] { return now; };
  cfg.rolling_episodes = 2;
  MonitorState m(cfg);
  m.OnEpisodeEnd(Ep(1, Outcome::kSuccess, true, 1.0, 10));
  EpisodeResult hit = Ep(2, Outcome::kCollision, true, 0.5, 30);
  hit.collision.with = CollisionObject::kHuman;  // an adult walked into the robot
  hit.collision.class_index = 0;
  hit.collision.robot_closing_mps = -0.2;
  hit.collision.human_closing_mps = 0.6;
  m.OnEpisodeEnd(hit);
  m.OnEpisodeEnd(Ep(3, Outcome::kSuccess, true, 2.1, 0));
  m.OnEpisodeEnd(Ep(4, Outcome::kSuccess, false, 0.0, 99));  // incomplete: excluded
  m.OnRejected("s1", "malformed", 3);
  m.OnRejected("s1", "duplicate");
  const std::string t = m.PrometheusText();
  EXPECT_TRUE(HasLine(t, "navsafe_eval_episodes_total{outcome=\"success\"} 2")) << t;
  EXPECT_TRUE(HasLine(t, "navsafe_eval_episodes_total{outcome=\"collision\"} 1"));
  EXPECT_TRUE(HasLine(t, "navsafe_eval_episodes_total{outcome=\"incomplete\"} 1"));
  EXPECT_TRUE(HasLine(t, "navsafe_eval_success_rate 0.6666666667"));
  EXPECT_TRUE(HasLine(t, "navsafe_eval_collision_rate 0.3333333333"));
  // Rolling window of 2: collision, success.
  EXPECT_TRUE(HasLine(t, "navsafe_eval_rolling_success_rate 0.5"));
  // Adult: (1.0 + 3.0 + 0) s / 3 human-steps static; any-step (0.5 + 1.5 + 0)/3.
  EXPECT_TRUE(HasLine(t,
                      "navsafe_eval_zone_time_seconds{class=\"adult\",convention=\"human_steps\","
                      "zone=\"static\"} 1.333333333"))
      << t;
  EXPECT_TRUE(HasLine(t,
                      "navsafe_eval_zone_time_seconds{class=\"adult\",convention=\"any_step\","
                      "zone=\"static\"} 0.6666666667"));
  EXPECT_TRUE(HasLine(t, "navsafe_eval_min_distance_meters{class=\"adult\"} 1.2"));
  // The child was never present: no series for it.
  EXPECT_EQ(t.find("class=\"child\""), std::string::npos);
  EXPECT_TRUE(
      HasLine(t, "navsafe_eval_rejected_samples_total{server=\"s1\",reason=\"malformed\"} 3"));
  EXPECT_TRUE(
      HasLine(t, "navsafe_eval_rejected_samples_total{server=\"s1\",reason=\"duplicate\"} 1"));
  EXPECT_NE(t.find("# TYPE navsafe_eval_episodes_total counter"), std::string::npos);
  EXPECT_TRUE(HasLine(t, "navsafe_eval_collisions_total{with=\"adult\",driver=\"pedestrian\"} 1"))
      << t;
  EXPECT_EQ(t.find("driver=\"robot\""), std::string::npos);
}

TEST(MonitorState, StepsPerSecondPerServer) {
  double now = 0.0;
  MonitorConfig cfg;
  cfg.now = [&now] { return now; };
  cfg.rate_window_s = 5.0;
  MonitorState m(cfg);
  WorldSample s;
  // Server a: 100 samples/s for 10 s; server b: 20 samples/s.
  for (int i = 0; i < 1000; ++i) {
    now = i * 0.01;
    m.OnSample({"a", 0, 1}, s);
    if (i % 5 == 0) m.OnSample({"b", 3, 9}, s);
  }
  const std::string t = m.PrometheusText();
  auto value = [&t](const std::string& key) {
    const size_t p = t.find(key);
    return p == std::string::npos ? -1.0 : std::stod(t.substr(p + key.size()));
  };
  EXPECT_NEAR(value("navsafe_eval_steps_per_second{server=\"a\"} "), 100.0, 2.0);
  EXPECT_NEAR(value("navsafe_eval_steps_per_second{server=\"b\"} "), 20.0, 1.0);
  EXPECT_EQ(value("navsafe_eval_samples_total{server=\"a\"} "), 1000.0);
  // Idle for longer than the window: the rate falls to 0.
  now = 30.0;
  EXPECT_EQ(std::stod(m.PrometheusText().substr(
                m.PrometheusText().find("navsafe_eval_steps_per_second{server=\"a\"} ") + 42)),
            0.0);
}

TEST(MonitorState, SceneAndMetricsJsonParse) {
  double now = 0.0;
  MonitorConfig cfg;
  cfg.now = [&now] { return now; };
  cfg.scene_hz = 10.0;
  MonitorState m(cfg);
  EXPECT_EQ(m.SceneJson(nullptr), "");
  EpisodeInfo info;
  info.class_names = {"adult", "child", "elder"};
  info.class_static_zone_m = {1.0, 1.2, 1.5};
  info.walls = {Segment{Vec2(0, 0), Vec2(10, 0)}};
  m.OnEpisodeStart({"s", 2, 5}, info);
  WorldSample s;
  s.step = 7;
  s.robot_pos = Vec2(1, 2);
  HumanSample h;
  h.class_index = 2;
  h.pos = Vec2(3, 4);
  h.vel = Vec2(1, 0);
  h.in_dynamic = true;
  s.humans = {h};
  s.scan = {1.0f, 2.0f, 8.0f};
  m.OnSample({"s", 2, 5}, s);
  // A second sample 0.01 s later is not copied (10 Hz scenes).
  s.step = 8;
  now = 0.01;
  m.OnSample({"s", 2, 5}, s);
  uint64_t version = 0;
  const std::string js = m.SceneJson(&version);
  EXPECT_EQ(version, 1u);
  JsonValue j;
  ASSERT_TRUE(ParseJson(js, &j).ok()) << js;
  EXPECT_EQ(j.NumberOr("step", -1), 7);
  EXPECT_EQ(j.Find("robot")->NumberOr("x", 0), 1.0);
  const JsonValue& hj = j.Find("humans")->array()[0];
  EXPECT_EQ(hj.NumberOr("c", -1), 2);
  EXPECT_TRUE(hj.BoolOr("d", false));
  EXPECT_NEAR(hj.NumberOr("zd", 0), 1.5 * 1.0 + 1.5, 1e-9);  // k_v·v + d_sz
  EXPECT_EQ(j.Find("scan")->Find("ranges")->array().size(), 3u);
  EXPECT_EQ(j.Find("walls")->array().size(), 1u);

  m.OnEpisodeEnd(Ep(1, Outcome::kTimeout, true, 2.0, 4));
  JsonValue mj;
  ASSERT_TRUE(ParseJson(m.MetricsJson(), &mj).ok()) << m.MetricsJson();
  EXPECT_EQ(mj.NumberOr("timeout", -1), 1);
  EXPECT_EQ(mj.Find("rolling")->NumberOr("timeout", -1), 1.0);
  EXPECT_EQ(mj.Find("servers")->array().size(), 1u);
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
