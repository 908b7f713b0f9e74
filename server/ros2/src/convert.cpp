#include "navsafe/ros2/convert.h"

#include <algorithm>
#include <cmath>

namespace navsafe {
namespace ros2 {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kPersonHeight_m = 1.7;
constexpr int kCircleSegments = 32;

std_msgs::msg::dds_::ColorRGBA_ Colour(const Rgba& c, float alpha) {
  std_msgs::msg::dds_::ColorRGBA_ out;
  out.r(c.r);
  out.g(c.g);
  out.b(c.b);
  out.a(alpha);
  return out;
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

vm::Marker_ NewMarker(const bi::Time_& stamp, const std::string& frame, const char* ns, int id,
                      int type) {
  vm::Marker_ m;
  m.header().stamp(stamp);
  m.header().frame_id(frame);
  m.ns(ns);
  m.id(id);
  m.type(type);
  m.action(vm::Marker_Constants::ADD);
  m.pose().orientation().w(1.0);
  m.scale().x(1.0);
  m.scale().y(1.0);
  m.scale().z(1.0);
  return m;
}

// Points of an arc of radius r about (cx, cy) from angle a0 to a1 (z = 0.02).
void Arc(double cx, double cy, double r, double a0, double a1, std::vector<gm::Point_>* out) {
  const int n = std::max(2, int(std::ceil(kCircleSegments * (a1 - a0) / (2.0 * kPi))) + 1);
  for (int i = 0; i < n; ++i) {
    const double a = a0 + (a1 - a0) * double(i) / double(n - 1);
    out->push_back(Point(cx + r * std::cos(a), cy + r * std::sin(a), 0.02));
  }
}

}  // namespace

bi::Time_ ToTime(double t_s) {
  bi::Time_ t;
  if (!(t_s > 0.0)) return t;  // negative or NaN: 0
  double sec = std::floor(t_s);
  int64_t ns = std::llround((t_s - sec) * 1e9);
  if (ns >= 1000000000) {
    sec += 1.0;
    ns -= 1000000000;
  }
  t.sec(int32_t(std::min(sec, 2147483647.0)));
  t.nanosec(uint32_t(ns));
  return t;
}

RobotFrames FramesOf(const std::string& name) { return {name + "/odom", name + "/base_link"}; }

sensor_msgs::msg::dds_::LaserScan_ ToLaserScan(const float* ranges_m, int n, const ScanGeometry& g,
                                               const bi::Time_& stamp,
                                               const std::string& frame_id) {
  sensor_msgs::msg::dds_::LaserScan_ s;
  s.header().stamp(stamp);
  s.header().frame_id(frame_id);
  const double inc = n > 0 ? 2.0 * kPi / double(n) : 0.0;
  s.angle_min(float(g.first_beam_rad));
  s.angle_max(float(g.first_beam_rad + inc * double(std::max(n - 1, 0))));
  s.angle_increment(float(inc));
  s.time_increment(0.0f);  // every beam of a scan is taken at once
  s.scan_time(float(g.scan_time_s));
  s.range_min(0.0f);
  s.range_max(float(g.range_max_m));
  std::vector<float>& r = s.ranges();
  r.resize(size_t(std::max(n, 0)));
  const float max_m = float(g.range_max_m);
  for (int i = 0; i < n; ++i) {
    const float v = ranges_m[i];
    r[size_t(i)] = (std::isfinite(v) && v < max_m) ? v : INFINITY;
  }
  return s;
}

nav_msgs::msg::dds_::Odometry_ ToOdometry(const msg::RobotState& r, const bi::Time_& stamp,
                                          const RobotFrames& f) {
  nav_msgs::msg::dds_::Odometry_ o;
  o.header().stamp(stamp);
  o.header().frame_id(f.odom);
  o.child_frame_id(f.base_link);
  o.pose().pose().position(Point(r.x_m(), r.y_m(), 0.0));
  o.pose().pose().orientation(Yaw(r.theta_rad()));
  o.twist().twist().linear().x(r.v_mps());
  o.twist().twist().angular().z(r.w_radps());
  return o;
}

gm::TransformStamped_ ToTransform(const msg::RobotState& r, const bi::Time_& stamp,
                                  const RobotFrames& f) {
  gm::TransformStamped_ t;
  t.header().stamp(stamp);
  t.header().frame_id(f.odom);
  t.child_frame_id(f.base_link);
  t.transform().translation().x(r.x_m());
  t.transform().translation().y(r.y_m());
  t.transform().rotation(Yaw(r.theta_rad()));
  return t;
}

Rgba ClassColour(int k) {
  // Distinct hues (Okabe-Ito), readable on RViz's dark and Foxglove's light
  // backgrounds.
  static const Rgba kPalette[] = {
      {0.90f, 0.62f, 0.00f, 1.0f},  // orange
      {0.34f, 0.71f, 0.91f, 1.0f},  // sky blue
      {0.80f, 0.47f, 0.65f, 1.0f},  // reddish purple
      {0.94f, 0.89f, 0.26f, 1.0f},  // yellow
      {0.84f, 0.37f, 0.00f, 1.0f},  // vermillion
      {0.00f, 0.45f, 0.70f, 1.0f},  // blue
      {0.60f, 0.60f, 0.60f, 1.0f},  // grey
      {0.00f, 0.62f, 0.45f, 1.0f},  // bluish green
  };
  const int n = int(sizeof(kPalette) / sizeof(kPalette[0]));
  return kPalette[((k % n) + n) % n];
}

vm::MarkerArray_ ToPeopleMarkers(const msg::WorldState& w, const bi::Time_& stamp,
                                 const RobotFrames& f) {
  vm::MarkerArray_ out;
  std::vector<vm::Marker_>& ms = out.markers();
  ms.reserve(3 * w.humans().size() + 4);
  vm::Marker_ clear = NewMarker(stamp, f.odom, "", 0, vm::Marker_Constants::CUBE);
  clear.action(vm::Marker_Constants::DELETEALL);
  ms.push_back(clear);

  for (size_t i = 0; i < w.humans().size(); ++i) {
    const msg::HumanState& h = w.humans()[i];
    const Rgba c = ClassColour(h.class_index());
    const int id = int(i);
    vm::Marker_ body = NewMarker(stamp, f.odom, "people", id, vm::Marker_Constants::CYLINDER);
    body.pose().position(Point(h.x_m(), h.y_m(), 0.5 * kPersonHeight_m));
    body.scale().x(2.0 * h.radius_m());
    body.scale().y(2.0 * h.radius_m());
    body.scale().z(kPersonHeight_m);
    body.color(Colour(c, 0.9f));
    ms.push_back(body);

    if (h.static_zone_m() > 0.0) {
      vm::Marker_ sz =
          NewMarker(stamp, f.odom, "static_zone", id, vm::Marker_Constants::LINE_STRIP);
      sz.scale().x(0.03);  // line width
      Arc(h.x_m(), h.y_m(), h.static_zone_m(), 0.0, 2.0 * kPi, &sz.points());
      sz.color(Colour(c, h.in_static_zone() ? 1.0f : 0.5f));
      ms.push_back(sz);
    }
    if (h.dynamic_zone_m() > 0.0) {
      vm::Marker_ dz =
          NewMarker(stamp, f.odom, "dynamic_zone", id, vm::Marker_Constants::LINE_STRIP);
      dz.scale().x(h.in_dynamic_zone() ? 0.05 : 0.03);
      const double open = h.dynamic_opening_rad();
      if (open >= 2.0 * kPi - 1e-9) {
        Arc(h.x_m(), h.y_m(), h.dynamic_zone_m(), 0.0, 2.0 * kPi, &dz.points());
      } else {
        const double a0 = h.dynamic_heading_rad() - 0.5 * open;
        dz.points().push_back(Point(h.x_m(), h.y_m(), 0.02));
        Arc(h.x_m(), h.y_m(), h.dynamic_zone_m(), a0, a0 + open, &dz.points());
        dz.points().push_back(Point(h.x_m(), h.y_m(), 0.02));
      }
      dz.color(Colour(c, h.in_dynamic_zone() ? 1.0f : 0.7f));
      ms.push_back(dz);
    }
  }

  vm::Marker_ goal = NewMarker(stamp, f.odom, "goal", 0, vm::Marker_Constants::CYLINDER);
  goal.pose().position(Point(w.goal_x_m(), w.goal_y_m(), 0.005));
  goal.scale().x(2.0 * w.goal_radius_m());
  goal.scale().y(2.0 * w.goal_radius_m());
  goal.scale().z(0.01);
  goal.color(Colour({0.0f, 0.8f, 0.2f, 1.0f}, 0.6f));
  ms.push_back(goal);

  const msg::RobotState& r = w.robot();
  vm::Marker_ robot = NewMarker(stamp, f.odom, "robot", 0, vm::Marker_Constants::CYLINDER);
  robot.pose().position(Point(r.x_m(), r.y_m(), 0.1));
  robot.pose().orientation(Yaw(r.theta_rad()));
  robot.scale().x(2.0 * w.robot_radius_m());
  robot.scale().y(2.0 * w.robot_radius_m());
  robot.scale().z(0.2);
  robot.color(Colour({0.1f, 0.3f, 1.0f, 1.0f}, 0.8f));
  ms.push_back(robot);
  vm::Marker_ heading = NewMarker(stamp, f.odom, "robot", 1, vm::Marker_Constants::LINE_STRIP);
  heading.scale().x(0.04);
  heading.points().push_back(Point(r.x_m(), r.y_m(), 0.21));
  heading.points().push_back(Point(r.x_m() + w.robot_radius_m() * std::cos(r.theta_rad()),
                                   r.y_m() + w.robot_radius_m() * std::sin(r.theta_rad()), 0.21));
  heading.color(Colour({1.0f, 1.0f, 1.0f, 1.0f}, 1.0f));
  ms.push_back(heading);
  return out;
}

TwistVerdict JudgeTwist(const gm::Twist_& t, const CommandBox& box) {
  TwistVerdict v;
  const double lx = t.linear().x();
  const double az = t.angular().z();
  v.other_axes = t.linear().y() != 0.0 || t.linear().z() != 0.0 || t.angular().x() != 0.0 ||
                 t.angular().y() != 0.0;
  if (!std::isfinite(lx) || !std::isfinite(az)) {
    v.nonfinite = true;
    return v;  // a stop, as the server replaces a non-finite action
  }
  v.v_mps = lx;
  v.w_radps = az;
  v.out_of_box =
      lx < box.v_min_mps || lx > box.v_max_mps || az < box.w_min_radps || az > box.w_max_radps;
  return v;
}

SimClock::SimClock(int num_robots, double dt_s) : robots_(size_t(num_robots)), dt_s_(dt_s) {}

double SimClock::Observe(int k, uint64_t episode_id, uint32_t step, bool done) {
  Robot& r = robots_[size_t(k)];
  if (!r.seen) {
    r.seen = true;
    r.t_s = now_s_;
  } else if (episode_id == r.episode) {
    if (step > r.step) r.t_s += dt_s_ * double(step - r.step);
  } else {
    // A new episode starts in the tick that ended the last one.
    r.t_s = std::max(r.t_s + (r.done ? 0.0 : dt_s_), now_s_);
  }
  r.episode = episode_id;
  r.step = step;
  r.done = done;
  now_s_ = std::max(now_s_, r.t_s);
  return r.t_s;
}

}  // namespace ros2
}  // namespace navsafe
