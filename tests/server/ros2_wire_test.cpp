// The ROS 2 message types (idl/ros2/ros2_msgs.idl) on the wire: the DDS type
// names ROS 2's middleware matches on, and the plain-CDR (XCDR1) bytes a ROS 2
// node reads, written out by hand from the .msg layouts.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "navsafe/ros2/ros2_msgsPubSubTypes.h"

namespace navsafe {
namespace {

using Payload = eprosima::fastrtps::rtps::SerializedPayload_t;

template <class Type, class T>
std::vector<uint8_t> Serialize(const T& sample) {
  Type type;
  Payload payload{type.getSerializedSizeProvider(const_cast<T*>(&sample))()};
  EXPECT_TRUE(type.serialize(const_cast<T*>(&sample), &payload));
  return std::vector<uint8_t>(payload.data, payload.data + payload.length);
}

// Little-endian writer for the expected bytes, aligned as plain CDR is
// (relative to the byte after the 4-byte encapsulation header).
struct Cdr {
  std::vector<uint8_t> bytes{0x00, 0x01, 0x00, 0x00};  // CDR_LE, options 0
  void Align(size_t n) {
    while ((bytes.size() - 4) % n != 0) bytes.push_back(0);
  }
  template <class T>
  void Put(T v) {
    Align(sizeof(T));
    uint8_t b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    bytes.insert(bytes.end(), b, b + sizeof(T));
  }
  void Str(const std::string& s) {
    Put<uint32_t>(static_cast<uint32_t>(s.size() + 1));
    bytes.insert(bytes.end(), s.begin(), s.end());
    bytes.push_back(0);
  }
};

TEST(Ros2WireTest, TypeNamesAreTheOnesRmwUses) {
  EXPECT_EQ(sensor_msgs::msg::dds_::LaserScan_PubSubType().getName(),
            std::string("sensor_msgs::msg::dds_::LaserScan_"));
  EXPECT_EQ(nav_msgs::msg::dds_::Odometry_PubSubType().getName(),
            std::string("nav_msgs::msg::dds_::Odometry_"));
  EXPECT_EQ(tf2_msgs::msg::dds_::TFMessage_PubSubType().getName(),
            std::string("tf2_msgs::msg::dds_::TFMessage_"));
  EXPECT_EQ(visualization_msgs::msg::dds_::MarkerArray_PubSubType().getName(),
            std::string("visualization_msgs::msg::dds_::MarkerArray_"));
  EXPECT_EQ(geometry_msgs::msg::dds_::Twist_PubSubType().getName(),
            std::string("geometry_msgs::msg::dds_::Twist_"));
  EXPECT_EQ(rosgraph_msgs::msg::dds_::Clock_PubSubType().getName(),
            std::string("rosgraph_msgs::msg::dds_::Clock_"));
}

TEST(Ros2WireTest, TwistIsSixDoubles) {
  geometry_msgs::msg::dds_::Twist_ t;
  t.linear().x(0.5);
  t.angular().z(-0.25);
  Cdr want;
  for (double v : {0.5, 0.0, 0.0, 0.0, 0.0, -0.25}) want.Put<double>(v);
  EXPECT_EQ((Serialize<geometry_msgs::msg::dds_::Twist_PubSubType>(t)), want.bytes);
}

TEST(Ros2WireTest, LaserScanLayout) {
  sensor_msgs::msg::dds_::LaserScan_ s;
  s.header().stamp().sec(12);
  s.header().stamp().nanosec(250000000u);
  s.header().frame_id("robot_0/base_scan");
  s.angle_min(-3.0f);
  s.angle_max(3.0f);
  s.angle_increment(0.5f);
  s.time_increment(0.0f);
  s.scan_time(0.1f);
  s.range_min(0.0f);
  s.range_max(4.0f);
  s.ranges({1.0f, 2.5f, 4.0f});
  Cdr want;
  want.Put<int32_t>(12);
  want.Put<uint32_t>(250000000u);
  want.Str("robot_0/base_scan");  // 18 bytes with NUL: the floats align after it
  for (float v : {-3.0f, 3.0f, 0.5f, 0.0f, 0.1f, 0.0f, 4.0f}) want.Put<float>(v);
  want.Put<uint32_t>(3);
  for (float v : {1.0f, 2.5f, 4.0f}) want.Put<float>(v);
  want.Put<uint32_t>(0);  // no intensities
  EXPECT_EQ((Serialize<sensor_msgs::msg::dds_::LaserScan_PubSubType>(s)), want.bytes);
}

TEST(Ros2WireTest, OdometryLayoutAndRoundTrip) {
  nav_msgs::msg::dds_::Odometry_ o;
  o.header().stamp().sec(1);
  o.header().frame_id("robot_1/odom");
  o.child_frame_id("robot_1/base_link");
  o.pose().pose().position().x(2.0);
  o.pose().pose().orientation().w(1.0);
  o.pose().covariance()[35] = 0.01;
  o.twist().twist().linear().x(0.3);
  Cdr want;
  want.Put<int32_t>(1);
  want.Put<uint32_t>(0);
  want.Str("robot_1/odom");
  want.Str("robot_1/base_link");
  for (double v : {2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0}) want.Put<double>(v);
  for (int i = 0; i < 36; ++i) want.Put<double>(i == 35 ? 0.01 : 0.0);
  for (double v : {0.3, 0.0, 0.0, 0.0, 0.0, 0.0}) want.Put<double>(v);
  for (int i = 0; i < 36; ++i) want.Put<double>(0.0);
  const std::vector<uint8_t> bytes = Serialize<nav_msgs::msg::dds_::Odometry_PubSubType>(o);
  EXPECT_EQ(bytes, want.bytes);

  nav_msgs::msg::dds_::Odometry_PubSubType type;
  Payload payload(static_cast<uint32_t>(bytes.size()));
  std::memcpy(payload.data, bytes.data(), bytes.size());
  payload.length = static_cast<uint32_t>(bytes.size());
  nav_msgs::msg::dds_::Odometry_ back;
  ASSERT_TRUE(type.deserialize(&payload, &back));
  EXPECT_EQ(back, o);
}

TEST(Ros2WireTest, MarkerFieldOrder) {
  // The Humble-and-later Marker: after `colors` come texture_resource,
  // texture (a CompressedImage), uv_coordinates, text, mesh_resource,
  // mesh_file and mesh_use_embedded_materials.
  visualization_msgs::msg::dds_::Marker_ m;
  m.ns("people");
  m.id(7);
  m.type(visualization_msgs::msg::dds_::Marker_Constants::CYLINDER);
  m.text("x");
  Cdr want;
  want.Put<int32_t>(0);
  want.Put<uint32_t>(0);
  want.Str("");  // frame_id
  want.Str("people");
  want.Put<int32_t>(7);
  want.Put<int32_t>(3);
  want.Put<int32_t>(0);
  for (int i = 0; i < 7 + 3; ++i) want.Put<double>(0.0);  // pose, scale
  for (int i = 0; i < 4; ++i) want.Put<float>(0.0f);      // color
  want.Put<int32_t>(0);                                   // lifetime
  want.Put<uint32_t>(0);
  want.Put<uint8_t>(0);   // frame_locked
  want.Put<uint32_t>(0);  // points
  want.Put<uint32_t>(0);  // colors
  want.Str("");           // texture_resource
  want.Put<int32_t>(0);   // texture.header
  want.Put<uint32_t>(0);
  want.Str("");
  want.Str("");           // texture.format
  want.Put<uint32_t>(0);  // texture.data
  want.Put<uint32_t>(0);  // uv_coordinates
  want.Str("x");          // text
  want.Str("");           // mesh_resource
  want.Str("");           // mesh_file.filename
  want.Put<uint32_t>(0);  // mesh_file.data
  want.Put<uint8_t>(0);   // mesh_use_embedded_materials
  EXPECT_EQ((Serialize<visualization_msgs::msg::dds_::Marker_PubSubType>(m)), want.bytes);
}

}  // namespace
}  // namespace navsafe
