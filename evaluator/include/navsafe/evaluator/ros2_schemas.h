// The ROS 2 message definitions of the types navsafe records in MCAP
// (schema encoding "ros2msg"), so Foxglove, rosbag2 and the mcap CLI decode
// the CDR payloads without a ROS installation.
//
// A schema's text is the type's .msg definition followed by each type it
// uses, recursively, once each: after a line of 80 '=' and a line
// "MSG: pkg/msg/Name" (the format rosbag2 writes, MCAP spec appendix
// "ros2msg"). The definitions hold every field and constant, in wire order,
// of the ROS 2 Humble-and-later .msg files that idl/ros2/ros2_msgs.idl
// (the generated types that serialise the payloads) was written from; the
// upstream comments are left out. Thread-safe (pure functions).
#pragma once

#include <string>
#include <vector>

#include "navsafe/common/status.h"

namespace navsafe {
namespace ros2 {

// The ros2msg schema text of `type` ("sensor_msgs/msg/LaserScan") into
// *text; NotFound for a type navsafe does not know.
Status Ros2MsgSchema(const std::string& type, std::string* text);

// Every type with a definition here ("builtin_interfaces/msg/Time", ...).
std::vector<std::string> KnownRos2Types();

}  // namespace ros2
}  // namespace navsafe
