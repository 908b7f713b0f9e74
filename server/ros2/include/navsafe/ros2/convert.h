// navsafe -> ROS 2 messages and back, without DDS: what the ROS 2 bridge
// (bridge.h) publishes for one robot, built from the navsafe samples it
// receives, and the verdict on a geometry_msgs/Twist it is sent.
//
// Frames (REP 105 shape, one tree per robot, since every env is a world of
// its own): "<robot>/odom" is the env's world frame (x right, y up: the
// navsafe world frame), "<robot>/base_link" the robot (x forward, y left).
// The pose is ground truth, so odom never drifts; an episode reset moves the
// robot (odom jumps). The scan is in base_link.
//
// Pure functions and a small clock; thread-compatible.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "navsafe/msg/protocol.h"
#include "navsafe/ros2/ros2_msgs.h"

namespace navsafe {
namespace ros2 {

namespace bi = builtin_interfaces::msg::dds_;
namespace gm = geometry_msgs::msg::dds_;
namespace vm = visualization_msgs::msg::dds_;

// Seconds -> builtin_interfaces/Time (non-negative, nanosec in [0, 1e9)).
bi::Time_ ToTime(double t_s);

// The frame names of robot `name` ("robot_0").
struct RobotFrames {
  std::string odom;       // "<name>/odom"
  std::string base_link;  // "<name>/base_link"
};
RobotFrames FramesOf(const std::string& name);

// What a scan needs of the server's ServerStatus.
struct ScanGeometry {
  double first_beam_rad = 0.0;  // beam 0 relative to the heading
  double range_max_m = 0.0;     // no return reads as this
  double scan_time_s = 0.1;     // dt: time between scans
};

// A navsafe scan (ranges [m], beam k at first_beam + k·2π/n) as a LaserScan in
// base_link. Readings at or beyond range_max (no return) and non-finite ones
// become +inf (REP 117: no return in range); range_min is 0.
sensor_msgs::msg::dds_::LaserScan_ ToLaserScan(const float* ranges_m, int n, const ScanGeometry& g,
                                               const bi::Time_& stamp, const std::string& frame_id);

// Ground-truth odometry: pose of base_link in odom, twist (the applied
// command: v along x, w about z) in base_link. Covariances are 0 (exact).
nav_msgs::msg::dds_::Odometry_ ToOdometry(const msg::RobotState& r, const bi::Time_& stamp,
                                          const RobotFrames& f);
// The same pose as odom -> base_link.
gm::TransformStamped_ ToTransform(const msg::RobotState& r, const bi::Time_& stamp,
                                  const RobotFrames& f);

// RGBA of pedestrian class `k` (a fixed palette, repeated past its end).
struct Rgba {
  float r, g, b, a;
};
Rgba ClassColour(int k);

// The people of one world state as markers in odom, after a DELETEALL (so
// people that left vanish): per human, namespace "people" (a cylinder of
// its radius, 1.7 m tall, in its class colour; id = its index),
// "static_zone" (a LINE_STRIP circle of radius static_zone_m) and
// "dynamic_zone" (a LINE_STRIP outline of the sector: radius dynamic_zone_m,
// opening dynamic_opening_rad about dynamic_heading_rad, a circle when the
// opening is 2π), both in the class colour, brighter while the robot is
// inside; plus "goal" (a flat green disc of the goal radius) and "robot" (a
// blue disc of the robot radius with a heading line).
vm::MarkerArray_ ToPeopleMarkers(const msg::WorldState& w, const bi::Time_& stamp,
                                 const RobotFrames& f);

// The verdict on one Twist for a differential-drive robot with the command
// box [v_min, v_max] x [w_min, w_max].
struct CommandBox {
  double v_min_mps = 0.0, v_max_mps = 1.0;
  double w_min_radps = -1.0, w_max_radps = 1.0;
};
struct TwistVerdict {
  double v_mps = 0.0;       // linear.x (0 when rejected)
  double w_radps = 0.0;     // angular.z (0 when rejected)
  bool nonfinite = false;   // linear.x or angular.z NaN/inf: replaced by a stop
  bool out_of_box = false;  // outside the box: the server clamps it
  bool other_axes = false;  // linear.y/z or angular.x/y non-zero: ignored
};
TwistVerdict JudgeTwist(const gm::Twist_& t, const CommandBox& box);

// One sim clock for all robots of a real-time server, from the per-env
// steps the bridge sees: every env steps once per tick, so the ticks a robot
// has advanced since the bridge first saw it, plus the clock's value then,
// is the server's tick count since the bridge started. Episodes restart
// StepHeader.step at 0; a robot whose step falls is at a new episode (its
// final observation carries the old episode's last step, but the bridge may
// see only the newest row). At a new episode a robot's time becomes the
// larger of its own time (+ one tick unless it saw the final row) and the
// clock's: the robots stay aligned. Time() is the largest robot time:
// monotonic. Thread-compatible.
class SimClock {
 public:
  SimClock(int num_robots, double dt_s);
  // The time of robot k's observation (episode, step) [s since the bridge
  // started]; call in arrival order per robot.
  double Observe(int k, uint64_t episode_id, uint32_t step, bool done);
  double Time() const { return now_s_; }

 private:
  struct Robot {
    bool seen = false;
    uint64_t episode = 0;
    uint32_t step = 0;
    bool done = false;
    double t_s = 0.0;
  };
  std::vector<Robot> robots_;
  double dt_s_;
  double now_s_ = 0.0;
};

}  // namespace ros2
}  // namespace navsafe
