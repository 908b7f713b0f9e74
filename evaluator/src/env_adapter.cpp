#include "navsafe/evaluator/env_adapter.h"

#include <limits>

namespace navsafe {
namespace eval {

ZoneParams ZoneParamsFromModel(const Model& m) {
  ZoneParams z;
  z.k_v = m.cfg.zones().k_v();
  z.a_v = m.cfg.zones().a_v();
  z.sector = m.cfg.zones().dynamic_model() != config::ZONE_DYNAMIC_DISC;
  return z;
}

std::vector<double> ClassStaticZones(const Model& m) {
  std::vector<double> r;
  for (const PedClass& c : m.classes) r.push_back(c.static_zone_m);
  return r;
}

std::vector<std::string> ClassNames(const Model& m) {
  std::vector<std::string> r;
  for (const PedClass& c : m.classes) r.push_back(c.name);
  return r;
}

EpisodeInfo InfoFromEnv(const Env& env) {
  const Model& m = env.model();
  EpisodeInfo info;
  info.seed = env.state().seed;
  info.scenario = env.scenario().name;
  info.goal = env.state().goal;
  info.dt_s = m.cfg.world().dt_s();
  info.robot_radius_m = m.cfg.robot().radius_m();
  info.class_names = ClassNames(m);
  info.class_static_zone_m = ClassStaticZones(m);
  info.zones = ZoneParamsFromModel(m);
  info.first_step = 0;
  if (env.scenario().world) {
    info.walls = env.scenario().world->segments();
    info.obstacles = env.scenario().world->circles();
  }
  return info;
}

void SampleFromEnv(const Env& env, const StepInfo* info, bool with_scan, WorldSample* out) {
  const WorldState& s = env.state();
  out->step = s.step;
  out->robot_pos = s.robot.pos;
  out->robot_theta_rad = s.robot.theta_rad;
  out->robot_v_mps = s.robot.v_mps;
  out->robot_w_radps = s.robot.w_radps;
  const std::vector<HumanDerived>& d = env.derived();
  out->humans.resize(s.humans.size());
  for (size_t i = 0; i < s.humans.size(); ++i) {
    const Human& h = s.humans[i];
    HumanSample& o = out->humans[i];
    o.class_index = h.class_index;
    o.pos = h.pos;
    o.vel = h.vel;
    o.radius_m = h.radius_m;
    o.in_static = i < d.size() && d[i].in_static;
    o.in_dynamic = i < d.size() && d[i].in_dynamic;
  }
  if (info) {
    out->min_scan_m = info->min_scan_m;
    out->server_contact = int8_t(info->geometric_contact);
  } else {
    out->min_scan_m = std::numeric_limits<double>::quiet_NaN();
    out->server_contact = -1;
  }
  if (with_scan) {
    const int n = env.layout().num_beams;
    out->scan.assign(env.scan(), env.scan() + n);
    out->scan_first_beam_rad = env.model().lidar.first_beam_rad;
  } else {
    out->scan.clear();
  }
}

}  // namespace eval
}  // namespace navsafe
