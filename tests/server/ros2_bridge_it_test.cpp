// The ROS 2 bridge end to end: navsafe-server started from the shipped
// configs/server/ros2.pbtxt (its domain, partition and transport set by the
// test, a robot prefix unique to the test, since ROS 2 topics have no
// partition) starts navsafe-ros2-bridge; a plain Fast DDS participant with
// the ROS 2 types (what a ROS 2 node on rmw_fastrtps is on the wire) reads
// the scans, odometry, TF, people and clock and drives a robot with Twist;
// a client on Eclipse Cyclone DDS (examples/cyclone) drives another.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "navsafe/ros2/ros2_msgsPubSubTypes.h"
#include "test_support.h"

namespace navsafe {
namespace {

namespace fdds = eprosima::fastdds::dds;
using ReturnCode_t = eprosima::fastrtps::types::ReturnCode_t;
using testing::ClientOpts;
using testing::Eventually;
using testing::MakeTestDds;
using testing::StartServer;

std::string ReadFile(const std::string& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

void ReplaceOnce(std::string* s, const std::string& from, const std::string& to) {
  const size_t at = s->find(from);
  ASSERT_NE(at, std::string::npos) << from;
  s->replace(at, from.size(), to);
}

// configs/server/ros2.pbtxt in t.dir with the test's robot prefix.
std::string Ros2Config(const testing::TestDds& t, const std::string& prefix) {
  std::string c = ReadFile(std::string(NAVSAFE_SOURCE_DIR) + "/configs/server/ros2.pbtxt");
  ReplaceOnce(
      &c, "env_config: \"../profiles/paper.pbtxt\"",
      std::string("env_config: \"") + NAVSAFE_SOURCE_DIR + "/configs/profiles/paper.pbtxt\"");
  ReplaceOnce(&c, "robot_prefix: \"robot_\"", "robot_prefix: \"" + prefix + "\"");
  const std::string path = t.dir + "/ros2.pbtxt";
  std::ofstream(path) << c;
  return path;
}

std::string UniquePrefix() { return "t" + std::to_string(getpid()) + "_robot_"; }

// A participant in the test's domain with ROS 2 endpoints (no partition).
struct RosPeer {
  fdds::DomainParticipant* p = nullptr;
  fdds::Publisher* pub = nullptr;
  fdds::Subscriber* sub = nullptr;
  ~RosPeer() { dds::DeleteParticipant(p); }

  Status Init(int domain) {
    dds::DdsOptions o;
    o.domain_id = domain;
    o.transport = dds::Transport::kLoopback;
    o.participant_name = "ros2-test-peer";
    NAVSAFE_RETURN_IF_ERROR(dds::CreateParticipant(o, nullptr, fdds::StatusMask::none(), &p));
    pub = p->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    sub = p->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    return pub != nullptr && sub != nullptr ? Status::Ok() : Status::Internal("endpoints");
  }
  template <class PubSub>
  fdds::DataReader* Reader(const std::string& topic, const char* profile) {
    fdds::Topic* t = nullptr;
    fdds::DataReader* r = nullptr;
    if (!dds::GetTopicOf<PubSub>(p, topic.c_str(), &t).ok()) return nullptr;
    if (!dds::CreateReader(sub, t, profile, nullptr, fdds::StatusMask::none(), &r).ok())
      return nullptr;
    return r;
  }
  template <class PubSub>
  fdds::DataWriter* Writer(const std::string& topic, const char* profile) {
    fdds::Topic* t = nullptr;
    fdds::DataWriter* w = nullptr;
    if (!dds::GetTopicOf<PubSub>(p, topic.c_str(), &t).ok()) return nullptr;
    if (!dds::CreateWriter(pub, t, profile, nullptr, fdds::StatusMask::none(), &w).ok())
      return nullptr;
    return w;
  }
};

// Takes every sample of `r` into `out` (the newest last); their count.
template <class T>
int TakeAll(fdds::DataReader* r, std::vector<T>* out) {
  int n = 0;
  T s;
  fdds::SampleInfo info;
  while (r->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    out->push_back(s);
    ++n;
  }
  return n;
}

double Stamp(const builtin_interfaces::msg::dds_::Time_& t) {
  return double(t.sec()) + 1e-9 * double(t.nanosec());
}

TEST(Ros2BridgeIt, FastDdsPeerReadsTheTopicsAndDrivesARobot) {
  auto t = MakeTestDds("ros2");
  const std::string prefix = UniquePrefix();
  server::ChildProcess srv;
  ASSERT_TRUE(StartServer(t, Ros2Config(t, prefix), "server", &srv).ok());
  RosPeer ros;
  ASSERT_TRUE(ros.Init(t.domain).ok());
  const std::string r0 = prefix + "0", r2 = prefix + "2";
  auto* scan_r = ros.Reader<sensor_msgs::msg::dds_::LaserScan_PubSubType>(
      "rt/" + r0 + "/scan", "ros2.sensor_data.reader");
  auto* odom_r = ros.Reader<nav_msgs::msg::dds_::Odometry_PubSubType>("rt/" + r2 + "/odom",
                                                                      "ros2.default.reader");
  auto* tf_r =
      ros.Reader<tf2_msgs::msg::dds_::TFMessage_PubSubType>("rt/tf", "ros2.default.reader");
  auto* people_r = ros.Reader<visualization_msgs::msg::dds_::MarkerArray_PubSubType>(
      "rt/" + r0 + "/people", "ros2.default.reader");
  auto* clock_r =
      ros.Reader<rosgraph_msgs::msg::dds_::Clock_PubSubType>("rt/clock", "ros2.sensor_data.reader");
  auto* cmd_w = ros.Writer<geometry_msgs::msg::dds_::Twist_PubSubType>("rt/" + r2 + "/cmd_vel",
                                                                       "ros2.default.writer");
  ASSERT_TRUE(scan_r && odom_r && tf_r && people_r && clock_r && cmd_w);

  // Scans: 360 beams from -pi/2, 8 m, sim-time stamps that advance.
  std::vector<sensor_msgs::msg::dds_::LaserScan_> scans;
  ASSERT_TRUE(Eventually(30.0, [&] {
    TakeAll(scan_r, &scans);
    return scans.size() >= 5;
  })) << srv.ReadLog();
  const auto& s = scans.back();
  EXPECT_EQ(s.header().frame_id(), r0 + "/base_link");
  ASSERT_EQ(s.ranges().size(), 360u);
  EXPECT_NEAR(s.angle_min(), -M_PI / 2, 1e-6);
  EXPECT_NEAR(s.angle_increment(), 2 * M_PI / 360, 1e-7);
  EXPECT_FLOAT_EQ(s.range_max(), 8.0f);
  int returns = 0;
  for (float v : s.ranges()) {
    EXPECT_TRUE(std::isinf(v) || (v > 0.0f && v < 8.0f)) << v;
    returns += std::isfinite(v) ? 1 : 0;
  }
  EXPECT_GT(returns, 0);  // the walls and people are seen
  EXPECT_GT(Stamp(scans.back().header().stamp()), Stamp(scans.front().header().stamp()));

  // Odometry of robot 2: frames, a unit quaternion, no command yet: stopped.
  std::vector<nav_msgs::msg::dds_::Odometry_> odoms;
  ASSERT_TRUE(Eventually(10.0, [&] {
    TakeAll(odom_r, &odoms);
    return odoms.size() >= 3;
  }));
  const auto& o = odoms.back();
  EXPECT_EQ(o.header().frame_id(), r2 + "/odom");
  EXPECT_EQ(o.child_frame_id(), r2 + "/base_link");
  const auto& q = o.pose().pose().orientation();
  EXPECT_NEAR(q.x() * q.x() + q.y() * q.y() + q.z() * q.z() + q.w() * q.w(), 1.0, 1e-9);
  EXPECT_EQ(o.twist().twist().linear().x(), 0.0);

  // TF: odom -> base_link of every robot.
  std::vector<tf2_msgs::msg::dds_::TFMessage_> tfs;
  std::set<std::string> children;
  ASSERT_TRUE(Eventually(10.0, [&] {
    TakeAll(tf_r, &tfs);
    for (const auto& m : tfs)
      for (const auto& x : m.transforms()) {
        EXPECT_EQ(x.header().frame_id(),
                  x.child_frame_id().substr(0, x.child_frame_id().find('/')) + "/odom");
        children.insert(x.child_frame_id());
      }
    return children.size() >= 4;
  }));
  for (int k = 0; k < 4; ++k)
    EXPECT_TRUE(children.count(prefix + std::to_string(k) + "/base_link"));

  // People: DELETEALL, then one body per human (7 in the paper profile) and zones.
  std::vector<visualization_msgs::msg::dds_::MarkerArray_> people;
  ASSERT_TRUE(Eventually(10.0, [&] {
    TakeAll(people_r, &people);
    return !people.empty();
  }));
  const auto& ms = people.back().markers();
  ASSERT_FALSE(ms.empty());
  EXPECT_EQ(ms[0].action(), visualization_msgs::msg::dds_::Marker_Constants::DELETEALL);
  int bodies = 0, zones = 0, goals = 0;
  for (const auto& m : ms) {
    bodies += m.ns() == "people";
    zones += m.ns() == "static_zone" || m.ns() == "dynamic_zone";
    goals += m.ns() == "goal";
    if (m.action() != visualization_msgs::msg::dds_::Marker_Constants::DELETEALL) {
      EXPECT_EQ(m.header().frame_id(), r0 + "/odom");
    }
  }
  EXPECT_EQ(bodies, 7);
  EXPECT_GE(zones, 7);
  EXPECT_EQ(goals, 1);

  // Clock: sim time that advances.
  std::vector<rosgraph_msgs::msg::dds_::Clock_> clocks;
  ASSERT_TRUE(Eventually(10.0, [&] {
    TakeAll(clock_r, &clocks);
    return clocks.size() >= 2 && Stamp(clocks.back().clock()) > Stamp(clocks.front().clock());
  }));

  // Drive robot 2: the odometry's twist follows the command and it moves.
  geometry_msgs::msg::dds_::Twist_ tw;
  tw.linear().x(0.4);
  tw.angular().z(0.25);
  odoms.clear();
  bool followed = Eventually(15.0, [&] {
    cmd_w->write(&tw);
    TakeAll(odom_r, &odoms);
    return !odoms.empty() && std::fabs(odoms.back().twist().twist().linear().x() - 0.4) < 1e-9 &&
           std::fabs(odoms.back().twist().twist().angular().z() - 0.25) < 1e-9;
  });
  ASSERT_TRUE(followed) << srv.ReadLog();
  // One step later the pose has advanced by about v·dt along the heading.
  std::vector<nav_msgs::msg::dds_::Odometry_> more;
  ASSERT_TRUE(Eventually(5.0, [&] {
    cmd_w->write(&tw);
    TakeAll(odom_r, &more);
    return more.size() >= 3;
  }));
  double moved = 0.0;
  for (size_t i = 1; i < more.size(); ++i) {
    const auto& a = more[i - 1].pose().pose().position();
    const auto& b = more[i].pose().pose().position();
    const double d = std::hypot(b.x() - a.x(), b.y() - a.y());
    if (d < 1.0) moved += d;  // not an episode reset
  }
  EXPECT_GT(moved, 0.02);

  // A NaN Twist: a stop, counted; the bridge and the server go on.
  geometry_msgs::msg::dds_::Twist_ bad;
  bad.linear().x(std::nan(""));
  bad.angular().z(0.1);
  ASSERT_TRUE(Eventually(10.0, [&] {
    cmd_w->write(&bad);
    odoms.clear();
    TakeAll(odom_r, &odoms);
    return !odoms.empty() && odoms.back().twist().twist().linear().x() == 0.0 &&
           odoms.back().twist().twist().angular().z() == 0.0;
  }));
  scans.clear();
  ASSERT_TRUE(Eventually(5.0, [&] { return TakeAll(scan_r, &scans) > 0; }));

  // Out of the action box (v_max 0.6 m/s, w_max pi/6 rad/s): clamped.
  geometry_msgs::msg::dds_::Twist_ fast;
  fast.linear().x(5.0);
  fast.angular().z(-3.0);
  ASSERT_TRUE(Eventually(10.0, [&] {
    cmd_w->write(&fast);
    odoms.clear();
    TakeAll(odom_r, &odoms);
    return !odoms.empty() && std::fabs(odoms.back().twist().twist().linear().x() - 0.6) < 1e-9 &&
           std::fabs(odoms.back().twist().twist().angular().z() + M_PI / 6) < 1e-9;
  }));

  // A clean stop: the server stops its bridge, which reports its counters.
  EXPECT_EQ(srv.Stop(15.0), 0);
  const std::string log = srv.ReadLog();
  EXPECT_NE(log.find("starting the ROS 2 bridge"), std::string::npos) << log;
  const size_t at = log.find("nonfinite=");
  ASSERT_NE(at, std::string::npos) << log;
  EXPECT_GE(std::atoi(log.c_str() + at + 10), 1) << log;
  const size_t box = log.find("out_of_box=");
  ASSERT_NE(box, std::string::npos) << log;
  EXPECT_GE(std::atoi(log.c_str() + box + 11), 1) << log;
  EXPECT_EQ(log.find("the ROS 2 bridge exited with code"), std::string::npos) << log;
}

TEST(Ros2BridgeIt, StandaloneBridgeOwnsTheEnvsWithItsRosSideInAnotherDomain) {
  auto t = MakeTestDds("ros2own");
  const std::string prefix = UniquePrefix();
  const std::string cfg = testing::WriteServerConfig(
      t, "rt", "num_envs: 2\nmode: MODE_REALTIME\ncommand_timeout_s: 0.5");
  server::ChildProcess srv;
  ASSERT_TRUE(StartServer(t, cfg, "server", &srv).ok());
  const int ros_domain = t.domain + 20;
  server::ChildProcess bridge;
  ASSERT_TRUE(bridge
                  .Start({NAVSAFE_ROS2_BRIDGE_EXE, "--domain", std::to_string(t.domain),
                          "--partition", t.partition, "--transport", "loopback", "--ros-domain",
                          std::to_string(ros_domain), "--robot-prefix", prefix, "--own",
                          "--server-timeout", "30"},
                         {{"ROS_DOMAIN_ID", "231"}}, t.dir + "/bridge.log")
                  .ok());
  RosPeer ros;
  ASSERT_TRUE(ros.Init(ros_domain).ok());
  auto* odom_r = ros.Reader<nav_msgs::msg::dds_::Odometry_PubSubType>("rt/" + prefix + "1/odom",
                                                                      "ros2.default.reader");
  auto* cmd_w = ros.Writer<geometry_msgs::msg::dds_::Twist_PubSubType>("rt/" + prefix + "1/cmd_vel",
                                                                       "ros2.default.writer");
  ASSERT_TRUE(odom_r && cmd_w);
  std::vector<nav_msgs::msg::dds_::Odometry_> odoms;
  ASSERT_TRUE(Eventually(30.0,
                         [&] {
                           TakeAll(odom_r, &odoms);
                           return !odoms.empty();
                         }))
      << bridge.ReadLog() << srv.ReadLog();

  // --own: the bridge RESET the envs and owns them.
  std::unique_ptr<client::Client> obs;
  ASSERT_TRUE(client::Client::Create(ClientOpts(t, "observer"), &obs).ok());
  const std::string id = testing::OnlyServerId(*obs, 30.0);
  ASSERT_FALSE(id.empty());
  ASSERT_TRUE(Eventually(10.0, [&] {
    client::ServerInfo si;
    if (!obs->Server(id, &si) || si.status.envs().size() != 2) return false;
    for (const auto& e : si.status.envs())
      if (std::string(e.owner().c_str()).rfind("navsafe-ros2-bridge-", 0) != 0) return false;
    return true;
  }));

  // Commands from the other domain drive robot 1.
  geometry_msgs::msg::dds_::Twist_ tw;
  tw.linear().x(0.2);
  tw.angular().z(0.1);
  ASSERT_TRUE(Eventually(15.0, [&] {
    cmd_w->write(&tw);
    odoms.clear();
    TakeAll(odom_r, &odoms);
    return !odoms.empty() && std::fabs(odoms.back().twist().twist().linear().x() - 0.2) < 1e-9 &&
           std::fabs(odoms.back().twist().twist().angular().z() - 0.1) < 1e-9;
  })) << bridge.ReadLog();

  // Nothing of it in the navsafe domain's ROS 2 topics (ROS_DOMAIN_ID was
  // overridden by --ros-domain; the navsafe side is another domain).
  RosPeer other;
  ASSERT_TRUE(other.Init(t.domain).ok());
  auto* stray = other.Reader<nav_msgs::msg::dds_::Odometry_PubSubType>("rt/" + prefix + "1/odom",
                                                                       "ros2.default.reader");
  ASSERT_NE(stray, nullptr);
  std::this_thread::sleep_for(std::chrono::seconds(2));
  std::vector<nav_msgs::msg::dds_::Odometry_> none;
  EXPECT_EQ(TakeAll(stray, &none), 0);

  EXPECT_EQ(bridge.Stop(10.0), 0) << bridge.ReadLog();
  EXPECT_NE(bridge.ReadLog().find("forwarded="), std::string::npos) << bridge.ReadLog();
  EXPECT_EQ(srv.Stop(15.0), 0);
}

#ifdef NAVSAFE_CYCLONE_DRIVE_EXE
// Cyclone DDS on loopback, without multicast (private network namespaces
// have none on lo), disposing promptly (docs/protocol.md).
std::string CycloneUri() {
  return "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/>"
         "</Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery>"
         "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>40"
         "</MaxAutoParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>"
         "<Internal><GenerateKeyhash>true</GenerateKeyhash></Internal></Domain></CycloneDDS>";
}

TEST(Ros2BridgeIt, CycloneClientDrivesARobotWithTwist) {
  auto t = MakeTestDds("ros2cyc");
  const std::string prefix = UniquePrefix();
  server::ChildProcess srv;
  ASSERT_TRUE(StartServer(t, Ros2Config(t, prefix), "server", &srv).ok());
  // An independent observer on the navsafe side: env 1's applied commands.
  std::unique_ptr<client::Client> obs;
  ASSERT_TRUE(client::Client::Create(ClientOpts(t, "observer"), &obs).ok());
  const std::string id = testing::OnlyServerId(*obs, 30.0);
  ASSERT_FALSE(id.empty()) << srv.ReadLog();
  client::AttachOptions follow;
  follow.reset = false;
  follow.batched = false;
  ASSERT_TRUE(obs->Attach({{id, 1}}, follow).ok());

  server::ChildProcess cyc;
  ASSERT_TRUE(cyc.Start({NAVSAFE_CYCLONE_DRIVE_EXE, "--domain", std::to_string(t.domain), "--robot",
                         prefix + "1", "--v", "0.3", "--w", "-0.2", "--seconds", "4"},
                        {{"CYCLONEDDS_URI", CycloneUri()}}, t.dir + "/cyclone.log")
                  .ok());
  bool applied = false;
  uint64_t seq = 0;
  msg::StepHeader h;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(40);
  while (cyc.running() && std::chrono::steady_clock::now() < end) {
    if (obs->WaitObservation(0, 0.5, &seq, &h, nullptr).ok() &&
        h.action_source() == msg::ACTION_LATEST && std::fabs(h.applied_v_mps() - 0.3) < 1e-9 &&
        std::fabs(h.applied_w_radps() + 0.2) < 1e-9) {
      applied = true;
    }
  }
  int code = -1;
  ASSERT_TRUE(cyc.Wait(10.0, &code)) << cyc.ReadLog();
  EXPECT_EQ(code, 0) << cyc.ReadLog() << "\n--- server:\n" << srv.ReadLog();
  EXPECT_NE(cyc.ReadLog().find("FOLLOWED"), std::string::npos) << cyc.ReadLog();
  EXPECT_TRUE(applied) << "the server never applied the Cyclone client's command";
  EXPECT_EQ(srv.Stop(15.0), 0);
}
#endif

}  // namespace
}  // namespace navsafe
