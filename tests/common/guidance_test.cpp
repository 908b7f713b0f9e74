// GoalGuide and the observation's goal guidance: the clearance test, a
// room with a door that a point follower crosses on the guide's subgoals,
// the empty arena where nothing changes, an unreachable goal, and the env
// that shows the subgoal while its rewards keep the true goal.
#include "navsafe/common/guidance.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "navsafe/common/env.h"
#include "navsafe/common/scenario.h"
#include "test_util.h"

namespace navsafe {
namespace {

// A 20 × 12 m room split at x = 8 by a 0.2 m partition with a door at
// y ∈ [7, 8.5] (the shape of configs/maps/room_blocks).
std::shared_ptr<StaticWorld> RoomWithDoor() {
  auto w = std::make_shared<StaticWorld>();
  w->AddArena(20.0, 12.0);
  BoxShape lower, upper;
  lower.center = {8.0, 3.5};
  lower.half_x = 0.1;
  lower.half_y = 3.5;
  upper.center = {8.0, 10.25};
  upper.half_x = 0.1;
  upper.half_y = 1.75;
  w->AddBox(lower);
  w->AddBox(upper);
  w->Build();
  return w;
}

TEST(GuidanceTest, SegmentClearMeasuresTheClearanceToSegmentsAndCircles) {
  StaticWorld w;
  w.AddArena(10.0, 8.0);
  BoxShape b;
  b.center = {5.0, 4.0};
  b.half_x = 0.5;
  b.half_y = 2.0;  // y ∈ [2, 6]
  w.AddBox(b);
  w.AddCircle({{2.0, 1.0}, 0.5});
  w.Build();
  EXPECT_FALSE(SegmentClear(w, {2.0, 4.0}, {8.0, 4.0}, 0.0));  // through the box
  // Along y = 7.5: 1.5 m above the box, 0.5 m below the top wall.
  EXPECT_TRUE(SegmentClear(w, {2.0, 7.5}, {8.0, 7.5}, 0.4));
  EXPECT_FALSE(SegmentClear(w, {2.0, 7.5}, {8.0, 7.5}, 0.6));
  // Past the disc at 1.0 m from its centre: 0.5 m from its edge.
  EXPECT_TRUE(SegmentClear(w, {1.0, 2.0}, {3.0, 2.0}, 0.45));
  EXPECT_FALSE(SegmentClear(w, {1.0, 2.0}, {3.0, 2.0}, 0.55));
}

TEST(GuidanceTest, APointFollowingTheSubgoalsFindsTheDoor) {
  const auto world = RoomWithDoor();
  GoalGuide guide;
  const Vec2 goal(15.0, 3.0);
  guide.Reset(world, goal, GuideOptions());
  Vec2 p(3.0, 3.0);
  Vec2 t = guide.Target(p);
  EXPECT_TRUE(guide.guiding());
  EXPECT_TRUE(guide.planned());
  EXPECT_FALSE(t.x == goal.x && t.y == goal.y);
  EXPECT_TRUE(SegmentClear(*world, p, t, GuideOptions().sight_clearance_m));
  // Step 0.1 m towards the target each time: through the door to the goal,
  // never touching the partition with a 0.3 m robot.
  int steps = 0;
  bool went_through_door = false;
  for (; steps < 1000 && (goal - p).Norm() > 0.1; ++steps) {
    t = guide.Target(p);
    const Vec2 d = t - p;
    const double n = d.Norm();
    p += n > 0.1 ? d * (0.1 / n) : d;
    ASSERT_FALSE(world->DiscOverlaps(p, 0.3)) << "step " << steps << " at " << p.x << ", " << p.y;
    if (std::fabs(p.x - 8.0) < 0.2) {
      went_through_door = true;
      EXPECT_GT(p.y, 7.0);
      EXPECT_LT(p.y, 8.5);
    }
  }
  EXPECT_LT((goal - p).Norm(), 0.1 + 1e-9);
  EXPECT_TRUE(went_through_door);
  // The shortest way is ~17.6 m (to the door and down again): no wandering.
  EXPECT_LT(steps, 200);
  EXPECT_FALSE(guide.guiding());  // the last stretch saw the goal itself
}

TEST(GuidanceTest, InAnEmptyArenaTheTargetIsTheGoalAndNothingIsPlanned) {
  auto world = std::make_shared<StaticWorld>();
  world->AddArena(33.3, 26.05);
  world->Build();
  GoalGuide guide;
  guide.Reset(world, {30.0, 25.0}, GuideOptions());
  for (const Vec2 p : {Vec2(0.31, 0.31), Vec2(16.0, 13.0), Vec2(33.0, 0.5), Vec2(1.0, 25.7)}) {
    const Vec2 t = guide.Target(p);
    EXPECT_EQ(t.x, 30.0);
    EXPECT_EQ(t.y, 25.0);
    EXPECT_FALSE(guide.guiding());
  }
  EXPECT_FALSE(guide.planned());
}

TEST(GuidanceTest, AnUnreachableGoalIsHandedOverUnchanged) {
  // The goal sits in a closed pen: no path, the policy gets the goal.
  auto world = std::make_shared<StaticWorld>();
  world->AddArena(20.0, 12.0);
  for (const Segment& s : {Segment{{14, 2}, {18, 2}}, Segment{{18, 2}, {18, 6}},
                           Segment{{18, 6}, {14, 6}}, Segment{{14, 6}, {14, 2}}}) {
    world->AddSegment(s);
  }
  world->Build();
  GoalGuide guide;
  guide.Reset(world, {16.0, 4.0}, GuideOptions());
  const Vec2 t = guide.Target({3.0, 4.0});
  EXPECT_TRUE(guide.planned());
  EXPECT_FALSE(guide.guiding());
  EXPECT_EQ(t.x, 16.0);
  EXPECT_EQ(t.y, 4.0);
}

TEST(GuidanceTest, AWorldTooLargeForAFieldGetsTheGoal) {
  // 400 × 400 m at 0.2 m would be 4 M cells (16 MB per env): not built.
  auto world = std::make_shared<StaticWorld>();
  world->AddArena(400.0, 400.0);
  world->AddSegment({{200, 100}, {200, 300}});
  world->Build();
  GoalGuide guide;
  guide.Reset(world, {300.0, 200.0}, GuideOptions());
  const Vec2 t = guide.Target({100.0, 200.0});
  EXPECT_TRUE(guide.planned());
  EXPECT_FALSE(guide.guiding());
  EXPECT_EQ(t.x, 300.0);
  // A coarser cell fits it, and then the wall is guided around.
  GuideOptions coarse;
  coarse.cell_m = 0.5;
  guide.Reset(world, {300.0, 200.0}, coarse);
  guide.Target({100.0, 200.0});
  EXPECT_TRUE(guide.guiding());
}

TEST(GuidanceTest, TheEnvShowsTheSubgoalAndKeepsTheTrueGoalForRewards) {
  auto guided = testing::LoadProfile("table1");
  auto plain = std::make_shared<Model>(*guided);
  plain->cfg.mutable_observation()->set_goal_guidance(false);
  ASSERT_TRUE(guided->cfg.observation().goal_guidance());  // the default
  auto sc = std::make_shared<Scenario>();
  sc->name = "door";
  sc->robot_start = {3.0, 3.0};
  sc->goal = {15.0, 3.0};
  sc->world = RoomWithDoor();
  Env a(guided), b(plain);
  ASSERT_TRUE(a.Reset(sc, 5, 0).ok());
  ASSERT_TRUE(b.Reset(sc, 5, 0).ok());
  const int r = a.layout().robot_offset;
  const double true_dist = (sc->goal - sc->robot_start).Norm();
  EXPECT_NEAR(b.observation()[r], true_dist, 1e-5);  // d_ag of the goal itself
  EXPECT_LT(a.observation()[r], true_dist - 1.0);    // a subgoal towards the door
  EXPECT_GT(a.observation()[r + 6], 0.5);            // ... to the robot's left (door at y 7–8.5)
  // The scans agree, and so do the rewards: progress is towards the true goal.
  for (int i = 0; i < a.layout().num_beams; ++i) {
    ASSERT_EQ(a.observation()[a.layout().scan_offset + i],
              b.observation()[b.layout().scan_offset + i]);
  }
  for (int k = 0; k < 5; ++k) {
    const StepInfo ia = a.Step({0.5, 0.3}), ib = b.Step({0.5, 0.3});
    EXPECT_EQ(ia.reward.total, ib.reward.total);
    EXPECT_EQ(ia.reward.progress, ib.reward.progress);
  }

  // In sight of the goal the two observations are the same.
  auto open = std::make_shared<Scenario>(*sc);
  open->robot_start = {10.0, 3.0};
  ASSERT_TRUE(a.Reset(open, 5, 1).ok());
  ASSERT_TRUE(b.Reset(open, 5, 1).ok());
  for (int i = 0; i < a.layout().size; ++i) ASSERT_EQ(a.observation()[i], b.observation()[i]);
}

TEST(GuidanceTest, AReplayedScenarioGivesTheSameObservationsAsAFreshEnv) {
  // The guide keeps its field across episodes of one world and goal; what it
  // shows must not depend on the episodes played before. The start sees the
  // goal through the door 0.27 m from its frame: in sight at the first step
  // (0.2 m), not with the 0.4 m asked once an episode has needed the guide,
  // which this one does when its left turn puts the partition in between.
  auto model = testing::LoadProfile("table1");
  auto sc = std::make_shared<Scenario>();
  sc->name = "door";
  sc->robot_start = {6.0, 8.25};
  sc->goal = {15.0, 8.15};
  sc->world = RoomWithDoor();
  auto play = [&](Env* env, uint64_t id) {
    std::vector<float> all;
    EXPECT_TRUE(env->Reset(sc, 9, id).ok());
    for (int k = 0; k < 60; ++k) {
      all.insert(all.end(), env->observation(), env->observation() + env->layout().size);
      if (env->Step({0.6, 0.5}).done) break;
    }
    return all;
  };
  Env replayed(model), fresh(model);
  const std::vector<float> first = play(&replayed, 0);
  const std::vector<float> second = play(&replayed, 1);
  EXPECT_EQ(first, second);
  EXPECT_EQ(first, play(&fresh, 0));
}

}  // namespace
}  // namespace navsafe
