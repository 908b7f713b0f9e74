// EpisodeAccumulator against hand-computed episodes: zone-time conventions,
// per-class distances, absent classes, continuity, contact disagreements.
#include "navsafe/evaluator/episode.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace navsafe {
namespace eval {
namespace {

constexpr int kAdult = 0, kChild = 1, kElder = 2;

EpisodeInfo ThreeClassInfo() {
  EpisodeInfo info;
  info.seed = 42;
  info.scenario = "hand";
  info.goal = Vec2(10.0, 0.0);
  info.dt_s = 0.1;
  info.robot_radius_m = 0.3;
  info.class_names = {"adult", "child", "elder"};
  return info;
}

HumanSample H(int cls, double x, double y, bool in_s = false, bool in_d = false) {
  HumanSample h;
  h.class_index = cls;
  h.pos = Vec2(x, y);
  h.radius_m = 0.3;
  h.in_static = in_s;
  h.in_dynamic = in_d;
  return h;
}

// Robot at x = 0.5·step on the x axis; adult at (3,4), elder1 at (1,1),
// elder2 at (2,-3); no child. Zone flags per step (step 0 never counts):
//   0: elder1 S            1: elder1 S, elder2 S, adult D
//   2: elder1 S+D, adult S 3: none                 4: elder2 D
WorldSample HandSample(int step) {
  WorldSample s;
  s.step = step;
  s.robot_pos = Vec2(0.5 * step, 0.0);
  const bool e1s = step == 0 || step == 1 || step == 2;
  const bool e1d = step == 2;
  const bool e2s = step == 1;
  const bool e2d = step == 4;
  const bool as = step == 2;
  const bool ad = step == 1;
  s.humans = {H(kAdult, 3.0, 4.0, as, ad), H(kElder, 1.0, 1.0, e1s, e1d),
              H(kElder, 2.0, -3.0, e2s, e2d)};
  return s;
}

TEST(EpisodeAccumulator, ZoneTimeConventionsDistancesAbsentClass) {
  EpisodeAccumulator acc;
  ASSERT_TRUE(acc.Start({"srv", 0, 7}, ThreeClassInfo()).ok());
  for (int k = 0; k <= 4; ++k) EXPECT_EQ(acc.Add(HandSample(k)), SampleVerdict::kAccepted);
  EpisodeEnd end;
  end.outcome = Outcome::kSuccess;
  end.steps = 4;
  const EpisodeResult& r = acc.End(end);
  ASSERT_TRUE(r.complete) << r.incomplete_reason;
  EXPECT_EQ(r.outcome, Outcome::kSuccess);
  EXPECT_EQ(r.steps, 4);
  EXPECT_NEAR(r.time_s, 0.4, 1e-12);
  EXPECT_NEAR(r.path_length_m, 2.0, 1e-12);
  EXPECT_NEAR(r.start_goal_m, 10.0, 1e-12);  // from the first sample (0,0) to (10,0)
  EXPECT_EQ(r.samples, 5);

  const ClassEpisodeStats& elder = r.classes[kElder];
  EXPECT_TRUE(elder.present);
  EXPECT_EQ(elder.count, 2);
  EXPECT_EQ(elder.human_steps_static, 3);   // 2 at step 1 + 1 at step 2
  EXPECT_EQ(elder.any_steps_static, 2);     // steps 1, 2
  EXPECT_EQ(elder.human_steps_dynamic, 2);  // step 2, step 4
  EXPECT_EQ(elder.any_steps_dynamic, 2);
  EXPECT_NEAR(r.ZoneSeconds(elder.human_steps_static), 0.3, 1e-12);
  EXPECT_NEAR(elder.min_dist_m, 1.0, 1e-12);  // elder1 at step 2: (1,0)->(1,1)
  EXPECT_TRUE(elder.closer_than_threshold);

  const ClassEpisodeStats& adult = r.classes[kAdult];
  EXPECT_EQ(adult.human_steps_static, 1);
  EXPECT_EQ(adult.human_steps_dynamic, 1);
  EXPECT_EQ(adult.any_steps_static, 1);
  EXPECT_EQ(adult.any_steps_dynamic, 1);
  EXPECT_NEAR(adult.min_dist_m, std::sqrt(17.0), 1e-12);  // step 4: (2,0)->(3,4)
  EXPECT_FALSE(adult.closer_than_threshold);
  // The nearest of the class where the robot started, (0,0), and ended, (2,0).
  EXPECT_NEAR(adult.start_dist_m, 5.0, 1e-12);
  EXPECT_NEAR(adult.end_dist_m, std::sqrt(17.0), 1e-12);
  EXPECT_NEAR(elder.start_dist_m, std::sqrt(2.0), 1e-12);  // elder1, not elder2's sqrt(13)
  EXPECT_NEAR(elder.end_dist_m, std::sqrt(2.0), 1e-12);    // elder1, not elder2's 3

  EXPECT_FALSE(r.classes[kChild].present);
  EXPECT_TRUE(std::isnan(r.classes[kChild].start_dist_m));
  EXPECT_TRUE(std::isnan(r.classes[kChild].end_dist_m));
  EXPECT_EQ(r.classes[kChild].human_steps_static, 0);
  EXPECT_EQ(r.contact_steps, 0);
  EXPECT_EQ(r.disagreement, Disagreement::kNone);
}

TEST(EpisodeAccumulator, GapMarksIncomplete) {
  EpisodeAccumulator acc;
  ASSERT_TRUE(acc.Start({"srv", 0, 1}, ThreeClassInfo()).ok());
  EXPECT_EQ(acc.Add(HandSample(0)), SampleVerdict::kAccepted);
  EXPECT_EQ(acc.Add(HandSample(1)), SampleVerdict::kAccepted);
  EXPECT_EQ(acc.Add(HandSample(3)), SampleVerdict::kGap);
  EXPECT_EQ(acc.Add(HandSample(4)), SampleVerdict::kAccepted);
  const EpisodeResult& r = acc.End({Outcome::kSuccess, 4});
  EXPECT_FALSE(r.complete);
  EXPECT_EQ(r.gaps, 1);
  EXPECT_NE(r.incomplete_reason.find("gap"), std::string::npos);
}

TEST(EpisodeAccumulator, DuplicateDroppedAndCounted) {
  EpisodeAccumulator acc;
  ASSERT_TRUE(acc.Start({"srv", 0, 1}, ThreeClassInfo()).ok());
  EXPECT_EQ(acc.Add(HandSample(0)), SampleVerdict::kAccepted);
  EXPECT_EQ(acc.Add(HandSample(1)), SampleVerdict::kAccepted);
  EXPECT_EQ(acc.Add(HandSample(1)), SampleVerdict::kDuplicate);
  EXPECT_EQ(acc.Add(HandSample(0)), SampleVerdict::kDuplicate);
  EXPECT_EQ(acc.Add(HandSample(2)), SampleVerdict::kAccepted);
  const EpisodeResult& r = acc.End({Outcome::kTimeout, 2});
  EXPECT_TRUE(r.complete) << r.incomplete_reason;
  EXPECT_EQ(r.duplicates, 2);
  EXPECT_EQ(r.samples, 3);
  EXPECT_NEAR(r.path_length_m, 1.0, 1e-12);
  // Zone counts unaffected by the duplicates: elder steps 1 (2 humans) + 2.
  EXPECT_EQ(r.classes[kElder].human_steps_static, 3);
}

TEST(EpisodeAccumulator, MissingTailAndHeadMarkIncomplete) {
  EpisodeAccumulator acc;
  ASSERT_TRUE(acc.Start({"srv", 0, 1}, ThreeClassInfo()).ok());
  for (int k = 0; k <= 3; ++k) acc.Add(HandSample(k));
  EpisodeResult r = acc.End({Outcome::kCollision, 4});
  EXPECT_FALSE(r.complete);
  EXPECT_NE(r.incomplete_reason.find("missing tail"), std::string::npos);

  ASSERT_TRUE(acc.Start({"srv", 0, 2}, ThreeClassInfo()).ok());
  for (int k = 1; k <= 4; ++k) acc.Add(HandSample(k));
  r = acc.End({Outcome::kSuccess, 4});
  EXPECT_FALSE(r.complete);
  EXPECT_NE(r.incomplete_reason.find("missing head"), std::string::npos);

  // The same stream is complete when the server publishes from step 1.
  EpisodeInfo info = ThreeClassInfo();
  info.first_step = 1;
  ASSERT_TRUE(acc.Start({"srv", 0, 3}, info).ok());
  for (int k = 1; k <= 4; ++k) acc.Add(HandSample(k));
  r = acc.End({Outcome::kSuccess, 4});
  EXPECT_TRUE(r.complete) << r.incomplete_reason;
  EXPECT_NEAR(r.path_length_m, 1.5, 1e-12);
}

TEST(EpisodeAccumulator, AbortIsIncompleteNeitherSuccessNorCollision) {
  EpisodeAccumulator acc;
  ASSERT_TRUE(acc.Start({"srv", 0, 1}, ThreeClassInfo()).ok());
  acc.Add(HandSample(0));
  acc.Add(HandSample(1));
  const EpisodeResult& r = acc.Abort("server srv lost");
  EXPECT_FALSE(r.complete);
  EXPECT_EQ(r.outcome, Outcome::kAborted);
  EXPECT_EQ(r.incomplete_reason, "server srv lost");
  EXPECT_EQ(acc.Add(HandSample(2)), SampleVerdict::kNotStarted);
}

TEST(EpisodeAccumulator, MalformedSamplesDroppedAndCounted) {
  EpisodeAccumulator acc;
  ASSERT_TRUE(acc.Start({"srv", 0, 1}, ThreeClassInfo()).ok());
  EXPECT_EQ(acc.Add(HandSample(0)), SampleVerdict::kAccepted);
  WorldSample nan_robot = HandSample(1);
  nan_robot.robot_pos.x = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(acc.Add(nan_robot), SampleVerdict::kMalformed);
  WorldSample bad_class = HandSample(1);
  bad_class.humans[0].class_index = 3;  // only 3 classes
  EXPECT_EQ(acc.Add(bad_class), SampleVerdict::kMalformed);
  WorldSample neg_radius = HandSample(1);
  neg_radius.humans[1].radius_m = -0.1;
  EXPECT_EQ(acc.Add(neg_radius), SampleVerdict::kMalformed);
  WorldSample inf_vel = HandSample(1);
  inf_vel.humans[2].vel.y = std::numeric_limits<double>::infinity();
  EXPECT_EQ(acc.Add(inf_vel), SampleVerdict::kMalformed);
  WorldSample neg_step = HandSample(1);
  neg_step.step = -3;
  EXPECT_EQ(acc.Add(neg_step), SampleVerdict::kMalformed);
  EXPECT_EQ(acc.Add(HandSample(1)), SampleVerdict::kAccepted);
  const EpisodeResult& r = acc.End({Outcome::kTimeout, 1});
  EXPECT_EQ(r.malformed, 5);
  EXPECT_EQ(r.samples, 2);
  EXPECT_TRUE(r.complete);
}

TEST(EpisodeAccumulator, InvalidInfoRejected) {
  EpisodeAccumulator acc;
  EpisodeInfo info = ThreeClassInfo();
  info.dt_s = 0.0;
  Status st = acc.Start({"srv", 0, 1}, info);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("dt_s"), std::string::npos);
  info = ThreeClassInfo();
  info.goal.x = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(acc.Start({"srv", 0, 1}, info).ok());
  info = ThreeClassInfo();
  info.class_static_zone_m = {1.0, 1.2};  // 3 classes
  st = acc.Start({"srv", 0, 1}, info);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("class_static_zone_m"), std::string::npos);
  EXPECT_EQ(acc.Add(HandSample(0)), SampleVerdict::kNotStarted);
}

TEST(EpisodeAccumulator, GeometricContactVersusLaserOutcome) {
  EpisodeInfo info = ThreeClassInfo();
  EpisodeAccumulator acc;
  // Child (r 0.25) at 0.5 m from the robot (r 0.3): discs overlap by 0.05 m.
  auto contact_sample = [](int step) {
    WorldSample s;
    s.step = step;
    s.robot_pos = Vec2(0.0, 0.0);
    HumanSample h = H(kChild, step == 1 ? 0.5 : 3.0, 0.0);
    h.radius_m = 0.25;
    s.humans = {h};
    s.server_contact = step == 1 ? 0 : 0;  // the server missed it
    return s;
  };
  ASSERT_TRUE(acc.Start({"srv", 0, 1}, info).ok());
  acc.Add(contact_sample(0));
  acc.Add(contact_sample(1));
  acc.Add(contact_sample(2));
  EpisodeResult r = acc.End({Outcome::kSuccess, 2});
  EXPECT_EQ(r.contact_steps, 1);
  EXPECT_EQ(r.first_contact_step, 1);
  EXPECT_EQ(r.disagreement, Disagreement::kGeometryOnly);
  EXPECT_EQ(r.server_contact_mismatches, 1);

  // Laser collision while the nearest disc is 0.01 m clear: laser only.
  ASSERT_TRUE(acc.Start({"srv", 0, 2}, info).ok());
  WorldSample s;
  s.step = 0;
  HumanSample h = H(kAdult, 0.61, 0.0);
  s.humans = {h};
  acc.Add(s);
  r = acc.End({Outcome::kCollision, 0});
  EXPECT_EQ(r.contact_steps, 0);
  EXPECT_EQ(r.disagreement, Disagreement::kLaserOnly);

  // A wall segment at x = 0.2 touches the robot disc (r 0.3).
  info.walls = {Segment{Vec2(0.2, -5.0), Vec2(0.2, 5.0)}};
  ASSERT_TRUE(acc.Start({"srv", 0, 3}, info).ok());
  WorldSample w;
  w.step = 0;
  acc.Add(w);
  r = acc.End({Outcome::kCollision, 0});
  EXPECT_EQ(r.contact_steps, 1);
  EXPECT_EQ(r.disagreement, Disagreement::kNone);
}

// One collision sample: robot at the origin heading +x at v; one human.
WorldSample CollisionSample(double v, const HumanSample& h) {
  WorldSample s;
  s.step = 0;
  s.robot_pos = Vec2(0.0, 0.0);
  s.robot_theta_rad = 0.0;
  s.robot_v_mps = v;
  s.humans = {H(kAdult, 9.0, 9.0), h};  // a far adult, and the one hit
  return s;
}

TEST(CollisionAttribution, WhoClosedInAlongTheLineOfCentres) {
  EpisodeAccumulator acc;
  // The robot drives at 0.6 m/s into an elder standing ahead: robot-driven.
  ASSERT_TRUE(acc.Start({"srv", 0, 1}, ThreeClassInfo()).ok());
  acc.Add(CollisionSample(0.6, H(kElder, 0.6, 0.0)));
  EpisodeResult r = acc.End({Outcome::kCollision, 0});
  EXPECT_EQ(r.collision.with, CollisionObject::kHuman);
  EXPECT_EQ(r.collision.class_index, kElder);
  EXPECT_NEAR(r.collision.robot_closing_mps, 0.6, 1e-12);
  EXPECT_NEAR(r.collision.human_closing_mps, 0.0, 1e-12);
  EXPECT_NEAR(r.collision.robot_speed_mps, 0.6, 1e-12);
  EXPECT_FALSE(r.collision.pedestrian_driven());

  // An adult walks at 0.8 m/s into the robot from behind while it drives
  // away at 0.6 m/s: the robot opens the gap, the adult closes it.
  HumanSample behind = H(kAdult, -0.6, 0.0);
  behind.vel = Vec2(0.8, 0.0);
  ASSERT_TRUE(acc.Start({"srv", 0, 2}, ThreeClassInfo()).ok());
  acc.Add(CollisionSample(0.6, behind));
  r = acc.End({Outcome::kCollision, 0});
  EXPECT_EQ(r.collision.with, CollisionObject::kHuman);
  EXPECT_EQ(r.collision.class_index, kAdult);
  EXPECT_NEAR(r.collision.robot_closing_mps, -0.6, 1e-12);
  EXPECT_NEAR(r.collision.human_closing_mps, 0.8, 1e-12);
  EXPECT_TRUE(r.collision.pedestrian_driven());

  // A child crossing from the side (+y, walking −y at 0.5) into a robot
  // that drives along x: only the child closes in along the line.
  HumanSample side = H(kChild, 0.0, 0.55);
  side.vel = Vec2(0.0, -0.5);
  ASSERT_TRUE(acc.Start({"srv", 0, 3}, ThreeClassInfo()).ok());
  acc.Add(CollisionSample(0.6, side));
  r = acc.End({Outcome::kCollision, 0});
  EXPECT_EQ(r.collision.class_index, kChild);
  EXPECT_NEAR(r.collision.robot_closing_mps, 0.0, 1e-12);
  EXPECT_NEAR(r.collision.human_closing_mps, 0.5, 1e-12);
  EXPECT_TRUE(r.collision.pedestrian_driven());

  // The attribution reads the last sample, not an earlier one.
  ASSERT_TRUE(acc.Start({"srv", 0, 4}, ThreeClassInfo()).ok());
  acc.Add(CollisionSample(0.0, behind));
  WorldSample last = CollisionSample(0.6, H(kElder, 0.6, 0.0));
  last.step = 1;
  acc.Add(last);
  r = acc.End({Outcome::kCollision, 1});
  EXPECT_EQ(r.collision.class_index, kElder);
  EXPECT_FALSE(r.collision.pedestrian_driven());
}

TEST(CollisionAttribution, StaticGeometryAndEpisodesThatDidNotCollide) {
  EpisodeInfo info = ThreeClassInfo();
  info.walls = {Segment{Vec2(0.3, -5.0), Vec2(0.3, 5.0)}};
  EpisodeAccumulator acc;
  // The wall is 0.3 m ahead, the nearest person 0.5 m clear of the centre.
  ASSERT_TRUE(acc.Start({"srv", 0, 1}, info).ok());
  acc.Add(CollisionSample(0.4, H(kChild, 0.0, -0.8)));
  EpisodeResult r = acc.End({Outcome::kCollision, 0});
  EXPECT_EQ(r.collision.with, CollisionObject::kStatic);
  EXPECT_EQ(r.collision.class_index, -1);
  EXPECT_TRUE(std::isnan(r.collision.robot_closing_mps));
  EXPECT_NEAR(r.collision.robot_speed_mps, 0.4, 1e-12);
  EXPECT_FALSE(r.collision.pedestrian_driven());

  // An evaluator told of no walls: nobody within reach of the laser rule,
  // so the laser saw static geometry.
  ASSERT_TRUE(acc.Start({"srv", 0, 2}, ThreeClassInfo()).ok());
  acc.Add(CollisionSample(0.4, H(kChild, 0.0, -1.5)));
  r = acc.End({Outcome::kCollision, 0});
  EXPECT_EQ(r.collision.with, CollisionObject::kStatic);

  // A person nearer than the wall is what was hit.
  ASSERT_TRUE(acc.Start({"srv", 0, 3}, info).ok());
  acc.Add(CollisionSample(0.4, H(kChild, 0.0, -0.55)));
  r = acc.End({Outcome::kCollision, 0});
  EXPECT_EQ(r.collision.with, CollisionObject::kHuman);
  EXPECT_EQ(r.collision.class_index, kChild);

  // No collision outcome, no attribution, even with contact.
  for (Outcome o : {Outcome::kSuccess, Outcome::kTimeout}) {
    ASSERT_TRUE(acc.Start({"srv", 0, 4}, ThreeClassInfo()).ok());
    acc.Add(CollisionSample(0.6, H(kElder, 0.5, 0.0)));
    r = acc.End({o, 0});
    EXPECT_EQ(r.collision.with, CollisionObject::kNone);
  }
  ASSERT_TRUE(acc.Start({"srv", 0, 5}, ThreeClassInfo()).ok());
  acc.Add(CollisionSample(0.6, H(kElder, 0.5, 0.0)));
  r = acc.Abort("server lost");
  EXPECT_EQ(r.collision.with, CollisionObject::kNone);
}

TEST(ZoneGeometry, StaticAndDynamicHandValues) {
  const ZoneParams z;  // k_v 1.5, a_v 1.5, sector
  EXPECT_TRUE(InStaticZone(Vec2(0, 0), Vec2(0.99, 0), 1.0));
  EXPECT_FALSE(InStaticZone(Vec2(0, 0), Vec2(1.0, 0), 1.0));  // strict
  // Adult walking +x at 1 m/s: d_dz = 1.5 + 1.0 = 2.5 m,
  // ϑ = (11π/6)·e^(−2.1) + π/6 = 0.7055 + 0.5236 = 1.2291 rad (±35.2°).
  const Vec2 v(1.0, 0.0);
  EXPECT_TRUE(InDynamicZone(Vec2(0, 0), v, Vec2(2.4, 0.0), 1.0, z));
  EXPECT_FALSE(InDynamicZone(Vec2(0, 0), v, Vec2(2.6, 0.0), 1.0, z));
  // 30° off the heading at 2 m: inside (30° < 35.2°); 40° off: outside.
  const double d30 = 30.0 * M_PI / 180.0, d40 = 40.0 * M_PI / 180.0;
  EXPECT_TRUE(InDynamicZone(Vec2(0, 0), v, Vec2(2 * std::cos(d30), 2 * std::sin(d30)), 1.0, z));
  EXPECT_FALSE(InDynamicZone(Vec2(0, 0), v, Vec2(2 * std::cos(d40), 2 * std::sin(d40)), 1.0, z));
  // Behind the walker at 0.5 m: outside the sector, inside the authors' disc.
  EXPECT_FALSE(InDynamicZone(Vec2(0, 0), v, Vec2(-0.5, 0.0), 1.0, z));
  ZoneParams disc = z;
  disc.sector = false;
  EXPECT_TRUE(InDynamicZone(Vec2(0, 0), v, Vec2(-0.5, 0.0), 1.0, disc));
  // Standing: the full static disc.
  EXPECT_TRUE(InDynamicZone(Vec2(0, 0), Vec2(0, 0), Vec2(-0.9, 0.0), 1.0, z));
  EXPECT_FALSE(InDynamicZone(Vec2(0, 0), Vec2(0, 0), Vec2(-1.1, 0.0), 1.0, z));
}

TEST(EpisodeAccumulator, OwnZoneGeometryDrivesAndCountsFlagMismatches) {
  EpisodeInfo info = ThreeClassInfo();
  info.class_static_zone_m = {1.0, 1.2, 1.5};
  EpisodeAccumulator acc;
  ASSERT_TRUE(acc.Start({"srv", 0, 1}, info).ok());
  // Elder (d_sz 1.5) standing at (1,0); robot at x = 0, 0.5, 1.0, 2.6.
  // Static-zone distances 1.0, 0.5, 0.0, 1.6 -> in at steps 0..2, out at 3.
  // Standing, so the dynamic zone is the same disc. Flags all false.
  const double xs[] = {0.0, 0.5, 1.0, 2.6};
  for (int k = 0; k < 4; ++k) {
    WorldSample s;
    s.step = k;
    s.robot_pos = Vec2(xs[k], 0.0);
    s.humans = {H(kElder, 1.0, 0.0)};
    acc.Add(s);
  }
  const EpisodeResult& r = acc.End({Outcome::kTimeout, 3});
  ASSERT_TRUE(r.complete);
  // Steps 1, 2 count (step 0 is the reset state).
  EXPECT_EQ(r.classes[kElder].human_steps_static, 2);
  EXPECT_EQ(r.classes[kElder].human_steps_dynamic, 2);
  // Mismatches vs the all-false flags: static and dynamic at steps 0, 1, 2.
  EXPECT_EQ(r.zone_flag_mismatches, 6);
  EXPECT_NEAR(r.classes[kElder].min_dist_m, 0.0, 1e-12);
}

TEST(EpisodeAccumulator, UnnamedClassesGrowOnDemand) {
  EpisodeInfo info = ThreeClassInfo();
  info.class_names.clear();
  EpisodeAccumulator acc;
  ASSERT_TRUE(acc.Start({"srv", 0, 1}, info).ok());
  WorldSample s;
  s.humans = {H(4, 0.0, 2.0)};
  EXPECT_EQ(acc.Add(s), SampleVerdict::kAccepted);
  const EpisodeResult& r = acc.End({Outcome::kTimeout, 0});
  ASSERT_EQ(r.classes.size(), 5u);
  EXPECT_EQ(r.class_names[4], "class4");
  EXPECT_TRUE(r.classes[4].present);
  EXPECT_FALSE(r.classes[0].present);
  EXPECT_NEAR(r.classes[4].min_dist_m, 2.0, 1e-12);
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
