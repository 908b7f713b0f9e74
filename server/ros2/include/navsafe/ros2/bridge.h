// navsafe::ros2::Bridge — a navsafe real-time server's robots as ROS 2
// topics, on the DDS wire alone (no ROS 2 install): for each env k, as robot
// "<prefix><k>",
//   publishes rt/<robot>/scan   sensor_msgs/LaserScan   (sensor-data QoS)
//             rt/<robot>/odom   nav_msgs/Odometry       (default QoS)
//             rt/tf             tf2_msgs/TFMessage      <robot>/odom -> <robot>/base_link
//             rt/<robot>/people visualization_msgs/MarkerArray (default QoS)
//             rt/clock          rosgraph_msgs/Clock     (sim time; optional)
//   subscribes rt/<robot>/cmd_vel geometry_msgs/Twist   (default QoS: reliable)
// Stamps are sim time (SimClock in convert.h): ROS 2 nodes run with
// use_sim_time. Frames and QoS: docs/ros2.md.
//
// The navsafe side is navsafe::client (attached to every env without a
// RESET: real-time envs are unowned and take anyone's commands; `own` RESETs
// them to take exclusive control) and a world-state reader for the people.
// A Twist goes to the server as the env's latest command (linear.x, angular.z);
// a non-finite one is counted and replaced by a stop, an out-of-box one is
// counted and clamped by the server, like any action.
//
// Thread-safety: Run() on one thread; Stop() and stats() from any thread.
// DDS listeners only hand samples over.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "navsafe/common/status.h"
#include "navsafe/idl/dds_setup.h"

namespace navsafe {
namespace ros2 {

struct BridgeOptions {
  dds::DdsOptions dds;     // where the navsafe server is (domain, partition, transport)
  std::string server_id;   // empty: the first live real-time server found
  int ros_domain_id = -1;  // ROS 2 side's DDS domain; -1 = dds.domain_id
  std::string robot_prefix = "robot_";  // robot k is "<prefix><k>"
  bool publish_clock = true;            // rt/clock
  bool own = false;                     // RESET the envs: exclusive control (else follow them)
  double server_timeout_s = 30.0;       // how long to wait for the server at start
  // The server must be seen (status heartbeat) at least this often, else
  // Run() returns Unavailable [s].
  double server_lost_s = 10.0;
};

struct BridgeStats {
  uint64_t scans = 0;              // LaserScan samples published
  uint64_t odoms = 0;              // Odometry (and TF) samples published
  uint64_t people = 0;             // MarkerArray samples published
  uint64_t clocks = 0;             // Clock samples published
  uint64_t twists = 0;             // Twist samples received
  uint64_t twists_forwarded = 0;   // sent to the server as commands
  uint64_t twists_dropped = 0;     // not sent: no observation of the robot yet, or a failed write
  uint64_t twists_nonfinite = 0;   // NaN/inf: replaced by a stop
  uint64_t twists_out_of_box = 0;  // outside the action box: clamped by the server
  uint64_t twists_other_axes = 0;  // linear.y/z or angular.x/y set: ignored
  uint64_t twists_malformed = 0;   // failed to deserialise (any ROS 2 reader of this process)
  uint64_t world_foreign = 0;      // world states of another server or instance
  uint64_t writes_failed = 0;      // DDS writes that returned an error
};

class Bridge {
 public:
  // Finds the server, attaches to its envs and creates the ROS 2 endpoints.
  // InvalidArgument for a lockstep server or a bad option; Unavailable when
  // no server shows up in server_timeout_s.
  static Status Create(const BridgeOptions& opt, std::unique_ptr<Bridge>* out);
  ~Bridge();
  Bridge(const Bridge&) = delete;
  Bridge& operator=(const Bridge&) = delete;

  const std::string& server_id() const;
  int num_robots() const;

  // Relays until Stop() (Ok) or until the server is lost (Unavailable).
  Status Run();
  void Stop();
  BridgeStats stats() const;

  class Impl;

 private:
  explicit Bridge(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// "rt/<robot>/<name>" and "rt/tf", "rt/clock": ROS 2 topic names on DDS.
std::string RosTopic(const std::string& ros_name);  // "/robot_0/scan" or "robot_0/scan"

// A ROS 2 name token: [A-Za-z_][A-Za-z0-9_]* (robot prefixes).
Status ValidateRobotPrefix(const std::string& prefix);

}  // namespace ros2
}  // namespace navsafe
