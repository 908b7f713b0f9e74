#include "navsafe/evaluator/mcap_recorder.h"

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastcdr/exceptions/Exception.h>
#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>

#include <cmath>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>

#include "navsafe/common/version.h"
#include "navsafe/common/zones.h"
#include "navsafe/evaluator/ros2_schemas.h"
#include "navsafe/ros2/ros2_msgs.h"

namespace navsafe {
namespace {

namespace bi = builtin_interfaces::msg::dds_;
namespace gm = geometry_msgs::msg::dds_;
namespace sm = sensor_msgs::msg::dds_;
namespace vm = visualization_msgs::msg::dds_;

constexpr uint64_t kEpisodeGapNs = 1000000000ull;
constexpr double kPersonHeightM = 1.7;
constexpr double kPi = 3.14159265358979323846;

// rosbag2's offered_qos_profiles (ROS 2 enum values: reliability 1
// reliable / 2 best effort, durability 1 transient local / 2 volatile,
// history 1 keep last), so `ros2 bag play` offers what ROS 2 would.
std::string QosYaml(int reliability, int durability, int depth) {
  const std::string inf = "    sec: 2147483647\n    nsec: 4294967295\n";
  return "- history: 1\n  depth: " + std::to_string(depth) +
         "\n  reliability: " + std::to_string(reliability) +
         "\n  durability: " + std::to_string(durability) + "\n  deadline:\n" + inf +
         "  lifespan:\n" + inf + "  liveliness: 1\n  liveliness_lease_duration:\n" + inf +
         "  avoid_ros_namespace_conventions: false\n";
}

bi::Time_ Stamp(uint64_t t_ns) {
  bi::Time_ t;
  t.sec(static_cast<int32_t>(t_ns / 1000000000ull));
  t.nanosec(static_cast<uint32_t>(t_ns % 1000000000ull));
  return t;
}

gm::Quaternion_ Yaw(double theta_rad) {
  gm::Quaternion_ q;
  q.z(std::sin(0.5 * theta_rad));
  q.w(std::cos(0.5 * theta_rad));
  return q;
}

gm::Point_ Point(double x, double y, double z) {
  gm::Point_ p;
  p.x(x);
  p.y(y);
  p.z(z);
  return p;
}

std_msgs::msg::dds_::ColorRGBA_ Color(float r, float g, float b, float a) {
  std_msgs::msg::dds_::ColorRGBA_ c;
  c.r(r);
  c.g(g);
  c.b(b);
  c.a(a);
  return c;
}

// A colour per pedestrian class index: the palette of navsafe's ROS 2
// bridge (ClassColour, server/ros2/src/convert.cpp: Okabe-Ito), so a class
// looks the same live and recorded. Keep the two in step.
std_msgs::msg::dds_::ColorRGBA_ ClassColor(int32_t class_index, float alpha) {
  static const float rgb[8][3] = {
      {0.90f, 0.62f, 0.00f},  // orange
      {0.34f, 0.71f, 0.91f},  // sky blue
      {0.80f, 0.47f, 0.65f},  // reddish purple
      {0.94f, 0.89f, 0.26f},  // yellow
      {0.84f, 0.37f, 0.00f},  // vermillion
      {0.00f, 0.45f, 0.70f},  // blue
      {0.60f, 0.60f, 0.60f},  // grey
      {0.00f, 0.62f, 0.45f},  // bluish green
  };
  const float* c = rgb[((class_index % 8) + 8) % 8];
  return Color(c[0], c[1], c[2], alpha);
}

vm::Marker_ NewMarker(const std::string& frame, uint64_t t_ns, const std::string& ns, int32_t id,
                      int32_t type) {
  vm::Marker_ m;
  m.header().stamp(Stamp(t_ns));
  m.header().frame_id(frame);
  m.ns(ns);
  m.id(id);
  m.type(type);
  m.action(vm::Marker_Constants::ADD);
  m.pose().orientation().w(1.0);
  return m;
}

// A zone around `c` at time t: a flat translucent disc (a CYLINDER), or
// for a sector the outline of its arc and radii (a LINE_STRIP, 16 arc
// segments). `strong`: the robot is inside it.
vm::Marker_ ZoneMarker(const ZoneGeometry& z, const Vec2& c, const std::string& odom_frame,
                       uint64_t t_ns, const std::string& ns, int32_t id, int32_t class_index,
                       bool strong) {
  if (z.full_disc) {
    vm::Marker_ m = NewMarker(odom_frame, t_ns, ns, id, vm::Marker_Constants::CYLINDER);
    m.pose().position(Point(c.x, c.y, 0.01));
    m.scale().x(2 * z.radius_m);
    m.scale().y(2 * z.radius_m);
    m.scale().z(0.02);
    m.color(ClassColor(class_index, strong ? 0.45f : 0.15f));
    return m;
  }
  constexpr int kArc = 16;
  vm::Marker_ m = NewMarker(odom_frame, t_ns, ns, id, vm::Marker_Constants::LINE_STRIP);
  m.scale().x(strong ? 0.06 : 0.03);
  m.color(ClassColor(class_index, strong ? 0.9f : 0.4f));
  auto& pts = m.points();
  pts.reserve(kArc + 3);
  pts.push_back(Point(c.x, c.y, 0.02));
  for (int k = 0; k <= kArc; ++k) {
    const double a = z.heading_rad - 0.5 * z.opening_rad + z.opening_rad * k / kArc;
    pts.push_back(Point(c.x + z.radius_m * std::cos(a), c.y + z.radius_m * std::sin(a), 0.02));
  }
  pts.push_back(Point(c.x, c.y, 0.02));
  return m;
}

// The .proto files of RecordEntry as a FileDescriptorSet (MCAP's protobuf
// schema), dependencies first.
std::string RecordDescriptorSet() {
  google::protobuf::FileDescriptorSet set;
  std::set<std::string> added;
  std::function<void(const google::protobuf::FileDescriptor*)> add =
      [&](const google::protobuf::FileDescriptor* f) {
        if (!added.insert(f->name()).second) return;
        for (int i = 0; i < f->dependency_count(); ++i) add(f->dependency(i));
        f->CopyTo(set.add_file());
      };
  add(record::RecordEntry::descriptor()->file());
  return set.SerializeAsString();
}

const char* VariantName(config::RewardVariant v) {
  switch (v) {
    case config::REWARD_STATIC:
      return "sz";
    case config::REWARD_DYNAMIC:
      return "dz";
    default:
      return "raw";
  }
}

}  // namespace

Status McapEpisodeRecorder::Open(const std::string& path, const McapRecorderOptions& options) {
  options_ = options;
  set_up_ = false;
  episode_start_ns_ = last_ns_ = 0;
  mcap::WriterOptions wo;
  // Not the "ros2" profile: it requires every channel to be CDR, and the
  // navsafe channels are protobuf and JSON.
  wo.profile = "";
  const BuildInfo& b = GetBuildInfo();
  wo.library = "navsafe " + b.version + " (git " + b.git_describe + ")";
  wo.chunk_size_bytes = options.chunk_size_bytes;
  return writer_.Open(path, wo);
}

Status McapEpisodeRecorder::SetUp(const Env& env) {
  const Model& m = env.model();
  dt_s_ = m.cfg.world().dt_s();
  const std::string& r = options_.robot;
  // Schemas, then channels, in one place: topic -> (type, QoS).
  auto ros = [&](const std::string& type, const std::string& topic, const std::string& qos,
                 uint16_t* channel) -> Status {
    std::string text;
    NAVSAFE_RETURN_IF_ERROR(ros2::Ros2MsgSchema(type, &text));
    uint16_t schema = 0;
    NAVSAFE_RETURN_IF_ERROR(writer_.AddSchema(type, "ros2msg", text, &schema));
    return writer_.AddChannel(schema, topic, "cdr", {{"offered_qos_profiles", qos}}, channel);
  };
  // ROS 2's defaults: sensor data best effort, the rest reliable; /world
  // transient local (latched).
  const std::string sensor = QosYaml(2, 2, 5), reliable = QosYaml(1, 2, 10),
                    tf_qos = QosYaml(1, 2, 100), latched = QosYaml(1, 1, 1);
  NAVSAFE_RETURN_IF_ERROR(ros("sensor_msgs/msg/LaserScan", "/" + r + "/scan", sensor, &scan_));
  NAVSAFE_RETURN_IF_ERROR(ros("nav_msgs/msg/Odometry", "/" + r + "/odom", reliable, &odom_));
  std::string tf_text;
  NAVSAFE_RETURN_IF_ERROR(ros2::Ros2MsgSchema("tf2_msgs/msg/TFMessage", &tf_text));
  uint16_t tf_schema = 0;
  NAVSAFE_RETURN_IF_ERROR(
      writer_.AddSchema("tf2_msgs/msg/TFMessage", "ros2msg", tf_text, &tf_schema));
  NAVSAFE_RETURN_IF_ERROR(
      writer_.AddChannel(tf_schema, "/tf", "cdr", {{"offered_qos_profiles", tf_qos}}, &tf_));
  std::string ma_text;
  NAVSAFE_RETURN_IF_ERROR(ros2::Ros2MsgSchema("visualization_msgs/msg/MarkerArray", &ma_text));
  uint16_t ma_schema = 0;
  NAVSAFE_RETURN_IF_ERROR(
      writer_.AddSchema("visualization_msgs/msg/MarkerArray", "ros2msg", ma_text, &ma_schema));
  NAVSAFE_RETURN_IF_ERROR(writer_.AddChannel(ma_schema, "/" + r + "/people", "cdr",
                                             {{"offered_qos_profiles", reliable}}, &people_));
  NAVSAFE_RETURN_IF_ERROR(
      writer_.AddChannel(ma_schema, "/world", "cdr", {{"offered_qos_profiles", latched}}, &world_));
  uint16_t rec_schema = 0;
  NAVSAFE_RETURN_IF_ERROR(writer_.AddSchema(record::RecordEntry::descriptor()->full_name(),
                                            "protobuf", RecordDescriptorSet(), &rec_schema));
  NAVSAFE_RETURN_IF_ERROR(
      writer_.AddChannel(rec_schema, "/navsafe/record", "protobuf", {}, &record_));
  NAVSAFE_RETURN_IF_ERROR(writer_.AddChannel(0, "/navsafe/episode", "json", {}, &episode_));

  mcap::KeyValues meta = options_.metadata;
  meta["profile"] = m.cfg.profile();
  meta["variant"] = VariantName(m.cfg.reward().variant());
  meta["dt_s"] = std::to_string(dt_s_);
  meta["robot"] = r;
  meta["lidar_beams"] = std::to_string(m.lidar.num_beams);
  std::string classes;
  for (const auto& c : m.classes) classes += (classes.empty() ? "" : ",") + c.name;
  meta["classes"] = classes;
  meta["navsafe_version"] = GetBuildInfo().version + " (git " + GetBuildInfo().git_describe + ")";
  NAVSAFE_RETURN_IF_ERROR(writer_.AddMetadata("navsafe", meta));
  set_up_ = true;
  return Status::Ok();
}

uint64_t McapEpisodeRecorder::StepTimeNs(int32_t step) const {
  return episode_start_ns_ + static_cast<uint64_t>(std::llround(step * dt_s_ * 1e9));
}

namespace {

// CDR with the encapsulation header (CDR little endian), as ROS 2 sends it.
template <class T>
Status ToCdr(const T& msg, std::vector<char>* buf, size_t* size) {
  buf->resize(4 + T::getCdrSerializedSize(msg) + 8);
  eprosima::fastcdr::FastBuffer fb(buf->data(), buf->size());
  eprosima::fastcdr::Cdr cdr(fb, eprosima::fastcdr::Cdr::LITTLE_ENDIANNESS,
                             eprosima::fastcdr::Cdr::DDS_CDR);
  try {
    cdr.serialize_encapsulation();
    msg.serialize(cdr);
  } catch (const eprosima::fastcdr::exception::Exception& e) {
    return Status::Internal(std::string("CDR serialisation failed: ") + e.what());
  }
  *size = cdr.getSerializedDataLength();
  return Status::Ok();
}

}  // namespace

#define NAVSAFE_PUT(channel, msg, t)                                                     \
  do {                                                                                   \
    size_t _n = 0;                                                                       \
    NAVSAFE_RETURN_IF_ERROR(ToCdr((msg), &buf_, &_n));                                   \
    NAVSAFE_RETURN_IF_ERROR(writer_.WriteMessage((channel), (t), (t), buf_.data(), _n)); \
  } while (0)

Status McapEpisodeRecorder::WriteRecord(const record::RecordEntry& e) {
  scratch_.clear();
  if (!e.SerializeToString(&scratch_)) return Status::Internal("record entry does not serialise");
  return writer_.WriteMessage(record_, last_ns_, last_ns_, scratch_.data(), scratch_.size());
}

Status McapEpisodeRecorder::BeginEpisode(const Env& env) {
  if (!set_up_) NAVSAFE_RETURN_IF_ERROR(SetUp(env));
  if (in_episode_) return Status::Internal(writer_.path() + ": episode begun twice");
  in_episode_ = true;
  steps_in_episode_ = 0;
  episode_id_ = env.state().episode_id;
  episode_start_ns_ = writer_.message_count() == 0 ? 0 : last_ns_ + kEpisodeGapNs;
  const uint64_t t = episode_start_ns_;
  last_ns_ = t;
  const std::string& r = options_.robot;
  const std::string odom_frame = r + "/odom";
  const Model& m = env.model();

  // The world: walls and obstacles of this episode's map, the goal and the
  // robot's footprint (drawn in its own frame, so it follows the TF).
  vm::MarkerArray_ world;
  vm::Marker_ clear = NewMarker(odom_frame, t, "", 0, 0);
  clear.action(vm::Marker_Constants::DELETEALL);
  world.markers().push_back(clear);
  const StaticWorld& sw = *env.scenario().world;
  vm::Marker_ walls = NewMarker(odom_frame, t, "walls", 0, vm::Marker_Constants::LINE_LIST);
  walls.scale().x(0.05);
  walls.color(Color(0.15f, 0.15f, 0.15f, 1.0f));
  for (const Segment& s : sw.segments()) {
    walls.points().push_back(Point(s.a.x, s.a.y, 0.0));
    walls.points().push_back(Point(s.b.x, s.b.y, 0.0));
  }
  world.markers().push_back(walls);
  int32_t id = 0;
  for (const Circle& c : sw.circles()) {
    vm::Marker_ o = NewMarker(odom_frame, t, "obstacles", id++, vm::Marker_Constants::CYLINDER);
    o.pose().position(Point(c.c.x, c.c.y, 0.25));
    o.scale().x(2 * c.r);
    o.scale().y(2 * c.r);
    o.scale().z(0.5);
    o.color(Color(0.3f, 0.3f, 0.3f, 1.0f));
    world.markers().push_back(o);
  }
  vm::Marker_ goal = NewMarker(odom_frame, t, "goal", 0, vm::Marker_Constants::CYLINDER);
  goal.pose().position(Point(env.state().goal.x, env.state().goal.y, 0.01));
  goal.scale().x(2 * env.goal_radius_m());
  goal.scale().y(2 * env.goal_radius_m());
  goal.scale().z(0.02);
  goal.color(Color(0.1f, 0.8f, 0.2f, 0.6f));
  world.markers().push_back(goal);
  vm::Marker_ robot = NewMarker(r + "/base_link", t, "robot", 0, vm::Marker_Constants::CYLINDER);
  const double rr = m.cfg.robot().radius_m();
  robot.pose().position(Point(0, 0, 0.15));
  robot.scale().x(2 * rr);
  robot.scale().y(2 * rr);
  robot.scale().z(0.3);
  robot.color(Color(0.1f, 0.3f, 1.0f, 0.8f));
  robot.frame_locked(true);
  world.markers().push_back(robot);
  NAVSAFE_PUT(world_, world, t);

  nlohmann::json j = {{"event", "begin"},
                      {"episode_id", env.state().episode_id},
                      {"seed", env.state().seed},
                      {"scenario", env.scenario().name},
                      {"goal", {env.state().goal.x, env.state().goal.y}},
                      {"humans", env.state().humans.size()}};
  const std::string js = j.dump();
  NAVSAFE_RETURN_IF_ERROR(writer_.WriteMessage(episode_, t, t, js.data(), js.size()));

  // The navsafe record: header, then the reset state as step 0.
  record::RecordEntry e;
  auto* h = e.mutable_header();
  h->set_seed(env.state().seed);
  h->set_episode_id(env.state().episode_id);
  h->set_scenario(env.scenario().name);
  h->set_goal_x(static_cast<float>(env.state().goal.x));
  h->set_goal_y(static_cast<float>(env.state().goal.y));
  h->set_dt(static_cast<float>(dt_s_));
  h->set_robot_radius(static_cast<float>(rr));
  for (const auto& c : m.classes) h->add_class_names(c.name);
  NAVSAFE_RETURN_IF_ERROR(WriteRecord(e));
  return WriteStep(env, nullptr);
}

Status McapEpisodeRecorder::WriteStep(const Env& env, const StepInfo* info) {
  const WorldState& s = env.state();
  const uint64_t t = std::max(StepTimeNs(s.step), last_ns_);
  last_ns_ = t;
  const std::string& r = options_.robot;
  const std::string odom_frame = r + "/odom";
  const Model& m = env.model();

  sm::LaserScan_ scan;
  scan.header().stamp(Stamp(t));
  scan.header().frame_id(r + "/base_link");
  const LidarParams& lp = m.lidar;
  const double inc = 2 * kPi / lp.num_beams;
  scan.angle_min(static_cast<float>(lp.first_beam_rad));
  scan.angle_max(static_cast<float>(lp.first_beam_rad + (lp.num_beams - 1) * inc));
  scan.angle_increment(static_cast<float>(inc));
  scan.time_increment(0.0f);
  scan.scan_time(static_cast<float>(dt_s_));
  scan.range_min(0.0f);
  scan.range_max(static_cast<float>(lp.range_max_m));
  // No return (at range_max) and non-finite readings are +inf (REP 117), as
  // navsafe's ROS 2 bridge publishes them.
  auto& ranges = scan.ranges();
  ranges.assign(env.scan(), env.scan() + lp.num_beams);
  for (float& v : ranges) {
    if (!std::isfinite(v) || v >= static_cast<float>(lp.range_max_m)) {
      v = std::numeric_limits<float>::infinity();
    }
  }
  NAVSAFE_PUT(scan_, scan, t);

  nav_msgs::msg::dds_::Odometry_ odom;
  odom.header().stamp(Stamp(t));
  odom.header().frame_id(r + "/odom");
  odom.child_frame_id(r + "/base_link");
  odom.pose().pose().position(Point(s.robot.pos.x, s.robot.pos.y, 0.0));
  odom.pose().pose().orientation(Yaw(s.robot.theta_rad));
  odom.twist().twist().linear().x(s.robot.v_mps);
  odom.twist().twist().angular().z(s.robot.w_radps);
  NAVSAFE_PUT(odom_, odom, t);

  tf2_msgs::msg::dds_::TFMessage_ tf;
  gm::TransformStamped_ ts;
  ts.header().stamp(Stamp(t));
  ts.header().frame_id(r + "/odom");
  ts.child_frame_id(r + "/base_link");
  ts.transform().translation().x(s.robot.pos.x);
  ts.transform().translation().y(s.robot.pos.y);
  ts.transform().rotation(Yaw(s.robot.theta_rad));
  tf.transforms().push_back(ts);
  NAVSAFE_PUT(tf_, tf, t);

  // People: a cylinder each in its class's colour, its static zone and its
  // dynamic zone (SPEC §4), stronger while the robot is inside.
  vm::MarkerArray_ people;
  if (s.step == 0 || steps_in_episode_ == 0) {
    vm::Marker_ clear = NewMarker(odom_frame, t, "", 0, 0);
    clear.action(vm::Marker_Constants::DELETEALL);
    people.markers().push_back(clear);
  }
  const auto& derived = env.derived();
  for (size_t i = 0; i < s.humans.size(); ++i) {
    const Human& h = s.humans[i];
    const auto id = static_cast<int32_t>(i);
    vm::Marker_ body = NewMarker(odom_frame, t, "people", id, vm::Marker_Constants::CYLINDER);
    body.pose().position(Point(h.pos.x, h.pos.y, 0.5 * kPersonHeightM));
    body.scale().x(2 * h.radius_m);
    body.scale().y(2 * h.radius_m);
    body.scale().z(kPersonHeightM);
    body.color(ClassColor(h.class_index, 1.0f));
    body.text(m.classes[h.class_index].name);
    people.markers().push_back(body);
    const double zone_m = m.classes[h.class_index].static_zone_m;
    const bool in_static = i < derived.size() && derived[i].in_static;
    const bool in_dynamic = i < derived.size() && derived[i].in_dynamic;
    people.markers().push_back(ZoneMarker(StaticZone(zone_m), h.pos, odom_frame, t, "static_zone",
                                          id, h.class_index, in_static));
    people.markers().push_back(
        ZoneMarker(DynamicZone(h.vel, zone_m, m.cfg.zones(), m.cfg.zones().dynamic_model()), h.pos,
                   odom_frame, t, "dynamic_zone", id, h.class_index, in_dynamic));
  }
  NAVSAFE_PUT(people_, people, t);

  record::RecordEntry e;
  *e.mutable_step() = MakeStepRecord(env, info);
  NAVSAFE_RETURN_IF_ERROR(WriteRecord(e));
  ++steps_in_episode_;
  return Status::Ok();
}

Status McapEpisodeRecorder::AddStep(const Env& env, const StepInfo& info) {
  if (!in_episode_) return Status::Internal(writer_.path() + ": step outside an episode");
  return WriteStep(env, &info);
}

Status McapEpisodeRecorder::EndEpisode(Outcome outcome, int32_t steps, double path_length_m) {
  if (!in_episode_) return Status::Internal(writer_.path() + ": episode ended twice");
  in_episode_ = false;
  record::RecordEntry e;
  e.mutable_footer()->set_outcome(static_cast<int32_t>(outcome));
  e.mutable_footer()->set_steps(steps);
  e.mutable_footer()->set_path_length(static_cast<float>(path_length_m));
  NAVSAFE_RETURN_IF_ERROR(WriteRecord(e));
  nlohmann::json j = {{"event", "end"},
                      {"episode_id", episode_id_},
                      {"outcome", OutcomeName(outcome)},
                      {"steps", steps},
                      {"path_length_m", path_length_m}};
  const std::string js = j.dump();
  NAVSAFE_RETURN_IF_ERROR(writer_.WriteMessage(episode_, last_ns_, last_ns_, js.data(), js.size()));
  return writer_.Flush();
}

Status McapEpisodeRecorder::Close() { return writer_.Close(); }

#undef NAVSAFE_PUT

}  // namespace navsafe
