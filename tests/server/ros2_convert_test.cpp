// navsafe -> ROS 2 conversions of the bridge (server/ros2/convert.h): scan
// geometry and REP 117 readings, odometry / TF poses, the people markers and
// the verdict on a Twist; the sim clock's monotonic, aligned stamps.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "navsafe/ros2/bridge.h"
#include "navsafe/ros2/convert.h"

namespace navsafe {
namespace ros2 {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(Ros2ConvertTest, RosNamesOnTheWire) {
  EXPECT_EQ(RosTopic("/robot_0/scan"), "rt/robot_0/scan");
  EXPECT_EQ(RosTopic("tf"), "rt/tf");
  EXPECT_TRUE(ValidateRobotPrefix("robot_").ok());
  EXPECT_TRUE(ValidateRobotPrefix("_r2").ok());
  for (const char* bad : {"", "0robot", "robot/", "robot-", "r b"}) {
    EXPECT_FALSE(ValidateRobotPrefix(bad).ok()) << bad;
  }
}

TEST(Ros2ConvertTest, TimeSplitsSecondsAndNanoseconds) {
  EXPECT_EQ(ToTime(12.25).sec(), 12);
  EXPECT_EQ(ToTime(12.25).nanosec(), 250000000u);
  EXPECT_EQ(ToTime(0.9999999999).sec(), 1);  // rounds into the next second
  EXPECT_EQ(ToTime(0.9999999999).nanosec(), 0u);
  EXPECT_EQ(ToTime(-3.0).sec(), 0);
  EXPECT_EQ(ToTime(std::nan("")).nanosec(), 0u);
}

TEST(Ros2ConvertTest, ScanGeometryAndNoReturnAsInfinity) {
  const float r[4] = {1.0f, 8.0f, std::numeric_limits<float>::quiet_NaN(), 7.5f};
  ScanGeometry g;
  g.first_beam_rad = -kPi / 2;
  g.range_max_m = 8.0;
  g.scan_time_s = 0.1;
  const auto s = ToLaserScan(r, 4, g, ToTime(3.5), "robot_0/base_link");
  EXPECT_EQ(s.header().frame_id(), "robot_0/base_link");
  EXPECT_EQ(s.header().stamp().sec(), 3);
  EXPECT_FLOAT_EQ(s.angle_min(), float(-kPi / 2));
  EXPECT_FLOAT_EQ(s.angle_increment(), float(kPi / 2));
  EXPECT_FLOAT_EQ(s.angle_max(), float(-kPi / 2 + 3 * kPi / 2));
  EXPECT_FLOAT_EQ(s.range_max(), 8.0f);
  EXPECT_FLOAT_EQ(s.scan_time(), 0.1f);
  ASSERT_EQ(s.ranges().size(), 4u);
  EXPECT_FLOAT_EQ(s.ranges()[0], 1.0f);
  EXPECT_TRUE(std::isinf(s.ranges()[1]));  // no return
  EXPECT_TRUE(std::isinf(s.ranges()[2]));  // not a number: no return either
  EXPECT_FLOAT_EQ(s.ranges()[3], 7.5f);
  EXPECT_TRUE(s.intensities().empty());
}

TEST(Ros2ConvertTest, OdometryAndTransformCarryThePoseAndTheAppliedCommand) {
  msg::RobotState r;
  r.x_m(1.5);
  r.y_m(-2.0);
  r.theta_rad(kPi / 2);
  r.v_mps(0.4);
  r.w_radps(-0.2);
  const RobotFrames f = FramesOf("robot_3");
  const auto o = ToOdometry(r, ToTime(1.0), f);
  EXPECT_EQ(o.header().frame_id(), "robot_3/odom");
  EXPECT_EQ(o.child_frame_id(), "robot_3/base_link");
  EXPECT_DOUBLE_EQ(o.pose().pose().position().x(), 1.5);
  EXPECT_DOUBLE_EQ(o.pose().pose().position().y(), -2.0);
  const auto& q = o.pose().pose().orientation();
  EXPECT_NEAR(q.z(), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(q.w(), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(2.0 * std::atan2(q.z(), q.w()), kPi / 2, 1e-12);
  EXPECT_DOUBLE_EQ(o.twist().twist().linear().x(), 0.4);
  EXPECT_DOUBLE_EQ(o.twist().twist().angular().z(), -0.2);
  const auto t = ToTransform(r, ToTime(1.0), f);
  EXPECT_EQ(t.header().frame_id(), "robot_3/odom");
  EXPECT_EQ(t.child_frame_id(), "robot_3/base_link");
  EXPECT_DOUBLE_EQ(t.transform().translation().x(), 1.5);
  EXPECT_EQ(t.transform().rotation(), q);
}

TEST(Ros2ConvertTest, PeopleMarkersPerHumanInItsClassColour) {
  msg::WorldState w;
  w.robot_radius_m(0.3);
  w.goal_x_m(5.0);
  w.goal_radius_m(0.5);
  msg::HumanState a;  // walking along +x: a sector zone
  a.class_index(1);
  a.x_m(2.0);
  a.radius_m(0.25);
  a.static_zone_m(0.8);
  a.dynamic_zone_m(1.6);
  a.dynamic_opening_rad(kPi / 2);
  a.dynamic_heading_rad(0.0);
  msg::HumanState b = a;  // standing: the zone is a disc
  b.class_index(2);
  b.x_m(-1.0);
  b.dynamic_opening_rad(2 * kPi);
  b.in_static_zone(true);
  w.humans({a, b});
  const auto m = ToPeopleMarkers(w, ToTime(2.0), FramesOf("robot_0"));
  const auto& ms = m.markers();
  ASSERT_GE(ms.size(), 1u);
  EXPECT_EQ(ms[0].action(), vm::Marker_Constants::DELETEALL);
  int people = 0, sectors = 0;
  for (const auto& x : ms) {
    EXPECT_EQ(x.header().frame_id(), "robot_0/odom");
    if (x.action() == vm::Marker_Constants::DELETEALL) continue;
    EXPECT_GT(x.color().a(), 0.0f) << x.ns();
    if (x.ns() == "people") {
      ++people;
      EXPECT_EQ(x.type(), vm::Marker_Constants::CYLINDER);
      const Rgba c = ClassColour(x.id() == 0 ? 1 : 2);
      EXPECT_EQ(x.color().r(), c.r);
      EXPECT_EQ(x.color().g(), c.g);
      EXPECT_DOUBLE_EQ(x.scale().x(), 0.5);
    }
    if (x.ns() == "dynamic_zone") {
      ++sectors;
      ASSERT_GE(x.points().size(), 3u);
      if (x.id() == 0) {
        // The sector: from the centre, the arc within ±π/4 of +x, back.
        EXPECT_DOUBLE_EQ(x.points().front().x(), 2.0);
        EXPECT_DOUBLE_EQ(x.points().back().x(), 2.0);
        for (size_t i = 1; i + 1 < x.points().size(); ++i) {
          const double dx = x.points()[i].x() - 2.0, dy = x.points()[i].y();
          EXPECT_NEAR(std::hypot(dx, dy), 1.6, 1e-9);
          EXPECT_LE(std::fabs(std::atan2(dy, dx)), kPi / 4 + 1e-9);
        }
      } else {
        for (const auto& p : x.points()) EXPECT_NEAR(std::hypot(p.x() + 1.0, p.y()), 1.6, 1e-9);
      }
    }
    if (x.ns() == "static_zone" && x.id() == 1) {
      EXPECT_EQ(x.color().a(), 1.0f);  // the robot is inside
    }
  }
  EXPECT_EQ(people, 2);
  EXPECT_EQ(sectors, 2);
  EXPECT_NE(ClassColour(1).b, ClassColour(2).b);
}

TEST(Ros2ConvertTest, TwistVerdicts) {
  CommandBox box{0.0, 0.6, -0.5, 0.5};
  gm::Twist_ t;
  t.linear().x(0.3);
  t.angular().z(-0.1);
  TwistVerdict v = JudgeTwist(t, box);
  EXPECT_FALSE(v.nonfinite || v.out_of_box || v.other_axes);
  EXPECT_DOUBLE_EQ(v.v_mps, 0.3);
  EXPECT_DOUBLE_EQ(v.w_radps, -0.1);

  t.linear().x(std::nan(""));
  v = JudgeTwist(t, box);
  EXPECT_TRUE(v.nonfinite);
  EXPECT_EQ(v.v_mps, 0.0);  // a stop
  EXPECT_EQ(v.w_radps, 0.0);

  t.linear().x(0.3);
  t.angular().z(std::numeric_limits<double>::infinity());
  EXPECT_TRUE(JudgeTwist(t, box).nonfinite);

  t.angular().z(0.0);
  t.linear().x(-2.0);  // reverse: outside the box, the server clamps it
  v = JudgeTwist(t, box);
  EXPECT_TRUE(v.out_of_box);
  EXPECT_FALSE(v.nonfinite);
  EXPECT_DOUBLE_EQ(v.v_mps, -2.0);

  t.linear().x(0.1);
  t.linear().y(0.5);  // a holonomic command: y is ignored
  EXPECT_TRUE(JudgeTwist(t, box).other_axes);
}

TEST(Ros2ConvertTest, SimClockIsMonotonicAndAlignsRobots) {
  SimClock c(2, 0.1);
  // Robot 0 joins at episode 3 step 40, robot 1 at episode 8 step 5: both
  // at the bridge's time 0.
  EXPECT_DOUBLE_EQ(c.Observe(0, 3, 40, false), 0.0);
  EXPECT_DOUBLE_EQ(c.Observe(1, 8, 5, false), 0.0);
  EXPECT_NEAR(c.Observe(0, 3, 41, false), 0.1, 1e-12);
  EXPECT_NEAR(c.Observe(1, 8, 6, false), 0.1, 1e-12);
  EXPECT_NEAR(c.Observe(0, 3, 43, false), 0.3, 1e-12);  // missed a row
  // Robot 1's episode ended unseen: its next episode's first row is one
  // tick on, and never behind the clock.
  EXPECT_NEAR(c.Observe(1, 9, 0, false), 0.3, 1e-12);
  EXPECT_NEAR(c.Observe(1, 9, 1, false), 0.4, 1e-12);
  // Robot 0 sees its final row (done), then the next episode in the same tick.
  EXPECT_NEAR(c.Observe(0, 3, 44, true), 0.4, 1e-12);
  EXPECT_NEAR(c.Observe(0, 4, 0, false), 0.4, 1e-12);
  EXPECT_NEAR(c.Time(), 0.4, 1e-12);
  // A late duplicate does not move time back.
  EXPECT_NEAR(c.Observe(0, 4, 0, false), 0.4, 1e-12);
}

}  // namespace
}  // namespace ros2
}  // namespace navsafe
