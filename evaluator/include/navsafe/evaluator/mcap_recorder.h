// Episode recordings as MCAP files that Foxglove (and rosbag2's MCAP
// storage, the mcap CLI) open without plugins: the robot's scan, odometry,
// TF and the people as ROS 2 messages (CDR, schema "ros2msg"), plus
// navsafe's own per-step record (the same RecordEntry as .navrec, as
// protobuf) and an episode summary (JSON). docs/recordings.md lists the
// topics, frames and time line.
//
// Topics (robot namespace "robot_0" by default; one robot per recording):
//   /robot_0/scan    sensor_msgs/msg/LaserScan, every step
//   /robot_0/odom    nav_msgs/msg/Odometry, every step
//   /tf              tf2_msgs/msg/TFMessage, every step: robot_0/odom -> robot_0/base_link
//   /robot_0/people  visualization_msgs/msg/MarkerArray, every step: people, their zones
//   /world           visualization_msgs/msg/MarkerArray, each episode: walls, obstacles,
//                    goal, robot
//   /navsafe/record  navsafe.record.RecordEntry (protobuf): header, every step, footer
//   /navsafe/episode JSON: episode start and end
// Frames as navsafe's ROS 2 bridge has them: robot_0/odom is the world
// frame (the markers are in it), robot_0/base_link the robot (the scan too).
// Time: every episode starts 1 s after the previous one ended; within one,
// step k is at k * dt (sim time, not wall time). Message log, publish and
// header stamps are that time.
//
// The payloads are serialised by the fastddsgen types of
// idl/ros2/ros2_msgs.idl (the ones navsafe's ROS 2 bridge publishes), each
// with the 4-byte CDR encapsulation header ROS 2 puts on the wire.
//
// Errors as mcap::Writer: the first is sticky and returned by every later
// call; the file appears at its path only after a successful Close()
// (until then "<path>.partial", flushed per episode). Not thread-safe.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "navsafe/common/mcap.h"
#include "navsafe/common/record.h"

namespace navsafe {

struct McapRecorderOptions {
  // Topic namespace and frame prefix of the robot ("robot_0": /robot_0/scan,
  // frame robot_0/base_link).
  std::string robot = "robot_0";
  // Chunk size of the file (mcap::WriterOptions).
  uint64_t chunk_size_bytes = uint64_t(1) << 20;
  // Extra entries of the "navsafe" metadata record (e.g. the policy).
  mcap::KeyValues metadata;
};

class McapEpisodeRecorder : public EpisodeRecorder {
 public:
  Status Open(const std::string& path, const McapRecorderOptions& options = McapRecorderOptions());
  Status BeginEpisode(const Env& env) override;
  Status AddStep(const Env& env, const StepInfo& info) override;
  // Closes the episode's chunk and flushes it to the .partial file.
  Status EndEpisode(Outcome outcome, int32_t steps, double path_length_m) override;
  Status Close() override;

  const mcap::Writer& writer() const { return writer_; }

 private:
  Status SetUp(const Env& env);
  Status WriteStep(const Env& env, const StepInfo* info);
  Status WriteRecord(const record::RecordEntry& e);
  uint64_t StepTimeNs(int32_t step) const;

  mcap::Writer writer_;
  McapRecorderOptions options_;
  bool set_up_ = false;
  uint16_t scan_ = 0, odom_ = 0, tf_ = 0, people_ = 0, world_ = 0, record_ = 0, episode_ = 0;
  double dt_s_ = 0.1;
  uint64_t episode_start_ns_ = 0;  // this episode's step 0
  uint64_t last_ns_ = 0;           // the latest message time
  bool in_episode_ = false;
  int32_t steps_in_episode_ = 0;
  uint64_t episode_id_ = 0;
  std::vector<char> buf_;  // CDR scratch
  std::string scratch_;
};

}  // namespace navsafe
