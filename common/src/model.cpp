#include "navsafe/common/model.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>
#include <google/protobuf/util/json_util.h>

#include <cmath>
#include <set>
#include <sstream>

#include "navsafe/common/file_io.h"
#include "navsafe/common/scenario.h"

namespace navsafe {
namespace {

using google::protobuf::FieldDescriptor;
using google::protobuf::Message;
using google::protobuf::Reflection;

// Collects text-format parse errors with their position.
class ErrorCollector : public google::protobuf::io::ErrorCollector {
 public:
  void AddError(int line, int column, const std::string& message) override {
    if (first.empty()) {
      first = "line " + std::to_string(line + 1) + ", column " + std::to_string(column + 1) + ": " +
              message;
    }
  }
  void AddWarning(int, int, const std::string&) override {}
  std::string first;
};

std::string FormatValue(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

// Every double/float field anywhere in the message must be finite.
Status CheckFinite(const Message& msg, const std::string& prefix, const std::string& source) {
  const Reflection* refl = msg.GetReflection();
  std::vector<const FieldDescriptor*> fields;
  refl->ListFields(msg, &fields);
  for (const FieldDescriptor* f : fields) {
    const std::string name = prefix.empty() ? f->name() : prefix + "." + f->name();
    if (f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
      if (f->is_repeated()) {
        for (int i = 0; i < refl->FieldSize(msg, f); ++i) {
          NAVSAFE_RETURN_IF_ERROR(CheckFinite(refl->GetRepeatedMessage(msg, f, i),
                                              name + "[" + std::to_string(i) + "]", source));
        }
      } else {
        NAVSAFE_RETURN_IF_ERROR(CheckFinite(refl->GetMessage(msg, f), name, source));
      }
    } else if (f->cpp_type() == FieldDescriptor::CPPTYPE_DOUBLE && !f->is_repeated()) {
      const double v = refl->GetDouble(msg, f);
      if (!std::isfinite(v)) {
        return Status::InvalidArgument(source + ": field '" + name + "' = " + FormatValue(v) +
                                       ": must be finite");
      }
      // No physical quantity of a scene (metres, seconds, m/s, weights) is
      // anywhere near this; a larger value is a typo that would overflow
      // later (tighter bounds per field follow in Validate).
      if (std::fabs(v) > 1e6) {
        return Status::InvalidArgument(source + ": field '" + name + "' = " + FormatValue(v) +
                                       ": must be in [-1e6, 1e6]");
      }
    }
  }
  return Status::Ok();
}

class Validator {
 public:
  explicit Validator(const std::string& source) : source_(source) {}
  // Records the first violated condition.
  void Require(bool cond, const std::string& field, double value, const std::string& rule) {
    if (!cond && st_.ok()) {
      st_ = Status::InvalidArgument(source_ + ": field '" + field + "' = " + FormatValue(value) +
                                    ": " + rule);
    }
  }
  void RequireStr(bool cond, const std::string& field, const std::string& value,
                  const std::string& rule) {
    if (!cond && st_.ok()) {
      st_ =
          Status::InvalidArgument(source_ + ": field '" + field + "' = \"" + value + "\": " + rule);
    }
  }
  Status status() const { return st_; }

 private:
  std::string source_;
  Status st_;
};

Status Validate(const config::EnvConfig& c, const std::string& source) {
  NAVSAFE_RETURN_IF_ERROR(CheckFinite(c, "", source));
  Validator v(source);
  const auto& w = c.world();
  v.Require(w.dt_s() > 0 && w.dt_s() <= 1.0, "world.dt_s", w.dt_s(), "must be in (0, 1] s");
  v.Require(w.max_steps() > 0 && w.max_steps() <= 10000000, "world.max_steps", w.max_steps(),
            "must be in [1, 1e7]");
  v.Require(w.arena_width_m() > 2, "world.arena_width_m", w.arena_width_m(), "must be > 2 m");
  v.Require(w.arena_height_m() > 2, "world.arena_height_m", w.arena_height_m(), "must be > 2 m");
  v.Require(w.num_static_obstacles() >= 0 && w.num_static_obstacles() <= 1000,
            "world.num_static_obstacles", w.num_static_obstacles(), "must be in [0, 1000]");
  v.Require(w.num_static_obstacles_min() >= 0 && w.num_static_obstacles_min() <= 1000,
            "world.num_static_obstacles_min", w.num_static_obstacles_min(), "must be in [0, 1000]");
  v.Require(w.obstacle_min_size_m() > 0, "world.obstacle_min_size_m", w.obstacle_min_size_m(),
            "must be > 0");
  v.Require(w.obstacle_max_size_m() >= w.obstacle_min_size_m(), "world.obstacle_max_size_m",
            w.obstacle_max_size_m(), "must be >= obstacle_min_size_m");
  const auto& r = c.robot();
  v.Require(r.radius_m() > 0, "robot.radius_m", r.radius_m(), "must be > 0");
  v.Require(r.v_max_mps() >= r.v_min_mps(), "robot.v_max_mps", r.v_max_mps(),
            "must be >= v_min_mps");
  v.Require(r.w_max_radps() >= r.w_min_radps(), "robot.w_max_radps", r.w_max_radps(),
            "must be >= w_min_radps");
  v.Require(r.collision_distance_m() > 0, "robot.collision_distance_m", r.collision_distance_m(),
            "must be > 0");
  v.Require(r.safety_stop_margin_m() >= 0 && r.safety_stop_margin_m() <= 2,
            "robot.safety_stop_margin_m", r.safety_stop_margin_m(), "must be in [0, 2] m");
  // Physical bounds: beyond them a config is a typo (1e300 m/s drives the
  // path length to inf), not an experiment.
  v.Require(w.arena_width_m() <= 1e4, "world.arena_width_m", w.arena_width_m(), "must be <= 1e4 m");
  v.Require(w.arena_height_m() <= 1e4, "world.arena_height_m", w.arena_height_m(),
            "must be <= 1e4 m");
  v.Require(r.radius_m() <= 10, "robot.radius_m", r.radius_m(), "must be <= 10 m");
  for (const auto& [name, value] : {std::pair<const char*, double>{"v_min_mps", r.v_min_mps()},
                                    {"v_max_mps", r.v_max_mps()},
                                    {"w_min_radps", r.w_min_radps()},
                                    {"w_max_radps", r.w_max_radps()}}) {
    v.Require(std::fabs(value) <= 100, std::string("robot.") + name, value,
              "must be in [-100, 100]");
  }
  {
    const auto& rw = c.reward();
    const auto* d = rw.GetDescriptor();
    const auto* refl = rw.GetReflection();
    for (int i = 0; i < d->field_count(); ++i) {
      const auto* fd = d->field(i);
      if (fd->cpp_type() != google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE || fd->is_repeated())
        continue;
      const double x = refl->GetDouble(rw, fd);
      v.Require(std::fabs(x) <= 1e6, "reward." + fd->name(), x, "must be in [-1e6, 1e6]");
    }
  }
  const auto& l = c.lidar();
  v.Require(l.num_beams() >= 1 && l.num_beams() <= 4096, "lidar.num_beams", l.num_beams(),
            "must be in [1, 4096]");
  v.Require(l.range_max_m() > 0 && l.range_max_m() <= 1000, "lidar.range_max_m", l.range_max_m(),
            "must be in (0, 1000] m");
  v.Require(l.noise_std_m() >= 0, "lidar.noise_std_m", l.noise_std_m(), "must be >= 0");
  v.Require(l.dropout_prob() >= 0 && l.dropout_prob() <= 1, "lidar.dropout_prob", l.dropout_prob(),
            "must be in [0, 1]");
  const auto& p = c.pedestrians();
  v.Require(p.class_capacity() >= 1 && p.class_capacity() <= 32, "pedestrians.class_capacity",
            p.class_capacity(), "must be in [1, 32]");
  v.Require(p.classes_size() >= 1, "pedestrians.classes", p.classes_size(),
            "at least one class is required");
  std::set<std::string> names;
  std::set<int> ids;
  for (int i = 0; i < p.classes_size(); ++i) {
    const auto& k = p.classes(i);
    const std::string f = "pedestrians.classes[" + std::to_string(i) + "]";
    v.RequireStr(!k.name().empty(), f + ".name", k.name(), "must not be empty");
    v.RequireStr(names.insert(k.name()).second, f + ".name", k.name(), "duplicate class name");
    v.Require(k.id() >= 0 && k.id() < p.class_capacity(), f + ".id", k.id(),
              "must be in [0, class_capacity)");
    v.Require(ids.insert(k.id()).second, f + ".id", k.id(), "duplicate class id");
    v.Require(k.has_desired_speed_mps() && k.desired_speed_mps() >= 0, f + ".desired_speed_mps",
              k.desired_speed_mps(), "required, must be >= 0");
    v.Require(k.desired_speed_mps() <= 10, f + ".desired_speed_mps", k.desired_speed_mps(),
              "must be <= 10 m/s (a pedestrian)");
    v.Require(k.has_radius_m() && k.radius_m() > 0, f + ".radius_m", k.radius_m(),
              "required, must be > 0");
    v.Require(k.radius_m() <= 5, f + ".radius_m", k.radius_m(), "must be <= 5 m");
    v.Require(k.has_static_zone_m() && k.static_zone_m() > 0, f + ".static_zone_m",
              k.static_zone_m(), "required, must be > 0");
    v.Require(k.static_zone_m() <= 100, f + ".static_zone_m", k.static_zone_m(),
              "must be <= 100 m");
    v.Require(!k.has_reward_zone_m() || k.reward_zone_m() > 0, f + ".reward_zone_m",
              k.reward_zone_m(), "must be > 0 when set");
    v.Require(k.reward_zone_m() <= 100, f + ".reward_zone_m", k.reward_zone_m(),
              "must be <= 100 m");
  }
  const auto& sf = p.social_force();
  v.Require(sf.relaxation_time_s() > 0, "pedestrians.social_force.relaxation_time_s",
            sf.relaxation_time_s(), "must be > 0");
  v.Require(sf.gamma() > 0, "pedestrians.social_force.gamma", sf.gamma(), "must be > 0");
  v.Require(sf.obstacle_sigma_m() > 0, "pedestrians.social_force.obstacle_sigma_m",
            sf.obstacle_sigma_m(), "must be > 0");
  v.Require(sf.max_speed_factor() > 0 && sf.max_speed_factor() <= 10,
            "pedestrians.social_force.max_speed_factor", sf.max_speed_factor(),
            "must be in (0, 10]");
  v.Require(sf.waypoint_radius_m() > 0, "pedestrians.social_force.waypoint_radius_m",
            sf.waypoint_radius_m(), "must be > 0");
  for (const auto& [name, value] :
       {std::pair<const char*, double>{"neighbor_range_m", sf.neighbor_range_m()},
        {"lambda_importance", sf.lambda_importance()},
        {"n", sf.n()},
        {"n_prime", sf.n_prime()},
        {"weight_desired", sf.weight_desired()},
        {"weight_social", sf.weight_social()},
        {"weight_obstacle", sf.weight_obstacle()}}) {
    v.Require(value >= 0, std::string("pedestrians.social_force.") + name, value, "must be >= 0");
  }
  v.Require(sf.speed_jitter_std_mps() >= 0 && sf.speed_jitter_std_mps() <= 5,
            "pedestrians.social_force.speed_jitter_std_mps", sf.speed_jitter_std_mps(),
            "must be in [0, 5] m/s");
  v.Require(p.random_waypoint_count() >= 1 && p.random_waypoint_count() <= 1024,
            "pedestrians.random_waypoint_count", p.random_waypoint_count(), "must be in [1, 1024]");
  v.Require(p.random_waypoint_min_sep_m() >= 0, "pedestrians.random_waypoint_min_sep_m",
            p.random_waypoint_min_sep_m(), "must be >= 0");
  v.Require(c.zones().k_v() >= 0, "zones.k_v", c.zones().k_v(), "must be >= 0");
  v.Require(c.zones().a_v() >= 0, "zones.a_v", c.zones().a_v(), "must be >= 0");
  const auto& o = c.observation();
  v.Require(o.max_humans() >= 0 && o.max_humans() <= 64, "observation.max_humans", o.max_humans(),
            "must be in [0, 64]");
  v.Require(o.human_range_m() > 0, "observation.human_range_m", o.human_range_m(), "must be > 0");
  if (o.class_permutation_size() > 0) {
    v.Require(o.class_permutation_size() == p.classes_size(), "observation.class_permutation",
              o.class_permutation_size(), "must list one entry per class");
    std::set<int> seen;
    for (int i = 0; i < o.class_permutation_size(); ++i) {
      const int k = o.class_permutation(i);
      v.Require(k >= 0 && k < p.classes_size() && seen.insert(k).second,
                "observation.class_permutation[" + std::to_string(i) + "]", k,
                "must be a permutation of the class indices");
    }
  }
  if (o.class_permutation_derangement()) {
    v.Require(o.class_permutation_per_episode(), "observation.class_permutation_derangement", 1,
              "needs observation.class_permutation_per_episode");
    v.Require(p.classes_size() >= 2, "observation.class_permutation_derangement", p.classes_size(),
              "needs at least two classes");
  }
  v.Require(o.guidance_cell_m() >= 0.02 && o.guidance_cell_m() <= 2.0,
            "observation.guidance_cell_m", o.guidance_cell_m(), "must be in [0.02, 2] m");
  for (const auto& [name, value] :
       {std::pair<const char*, double>{"guidance_path_clearance_m", o.guidance_path_clearance_m()},
        {"guidance_sight_clearance_m", o.guidance_sight_clearance_m()},
        {"guidance_goal_clearance_m", o.guidance_goal_clearance_m()}}) {
    v.Require(value >= 0 && value <= 5.0, std::string("observation.") + name, value,
              "must be in [0, 5] m");
  }
  v.Require(o.guidance_lookahead_m() > 0 && o.guidance_lookahead_m() <= 100,
            "observation.guidance_lookahead_m", o.guidance_lookahead_m(), "must be in (0, 100] m");
  const auto& s = c.scenario();
  v.Require(s.num_humans() >= 0 && s.num_humans() <= 200, "scenario.num_humans", s.num_humans(),
            "must be in [0, 200]");
  v.Require(s.min_start_goal_m() >= 0, "scenario.min_start_goal_m", s.min_start_goal_m(),
            "must be >= 0");
  v.Require(s.goal_radius_m() > 0, "scenario.goal_radius_m", s.goal_radius_m(), "must be > 0");
  v.Require(s.wall_margin_m() >= 0, "scenario.wall_margin_m", s.wall_margin_m(), "must be >= 0");
  v.Require(s.standing_fraction() >= 0 && s.standing_fraction() <= 1, "scenario.standing_fraction",
            s.standing_fraction(), "must be in [0, 1]");
  v.Require(s.standing_on_path_fraction() >= 0 && s.standing_on_path_fraction() <= 1,
            "scenario.standing_on_path_fraction", s.standing_on_path_fraction(),
            "must be in [0, 1]");
  v.Require(s.num_humans_min() >= 0 && s.num_humans_min() <= 200, "scenario.num_humans_min",
            s.num_humans_min(), "must be in [0, 200]");
  v.Require(s.empty_fraction() >= 0 && s.empty_fraction() <= 1, "scenario.empty_fraction",
            s.empty_fraction(), "must be in [0, 1]");
  v.Require(s.standing_pair_fraction() >= 0 && s.standing_pair_fraction() <= 1,
            "scenario.standing_pair_fraction", s.standing_pair_fraction(), "must be in [0, 1]");
  v.Require(s.crossing_fraction() >= 0 && s.crossing_fraction() <= 1, "scenario.crossing_fraction",
            s.crossing_fraction(), "must be in [0, 1]");
  v.Require(s.standing_pair_gap_min_m() > 0, "scenario.standing_pair_gap_min_m",
            s.standing_pair_gap_min_m(), "must be > 0");
  v.Require(s.standing_pair_gap_max_m() >= s.standing_pair_gap_min_m(),
            "scenario.standing_pair_gap_max_m", s.standing_pair_gap_max_m(),
            "must be >= scenario.standing_pair_gap_min_m");
  v.Require(s.standing_pair_lateral_max_m() >= 0, "scenario.standing_pair_lateral_max_m",
            s.standing_pair_lateral_max_m(), "must be >= 0");
  v.Require(s.encounter_start_goal_m() > 0, "scenario.encounter_start_goal_m",
            s.encounter_start_goal_m(), "must be > 0");
  v.Require(s.encounter_along_jitter() >= 0 && s.encounter_along_jitter() < 0.5,
            "scenario.encounter_along_jitter", s.encounter_along_jitter(), "must be in [0, 0.5)");
  v.Require(s.encounter_lateral_max_m() >= 0, "scenario.encounter_lateral_max_m",
            s.encounter_lateral_max_m(), "must be >= 0");
  v.Require(s.encounter_heading_noise_rad() >= 0, "scenario.encounter_heading_noise_rad",
            s.encounter_heading_noise_rad(), "must be >= 0");
  v.Require(s.encounter_gap_min_m() > 0, "scenario.encounter_gap_min_m", s.encounter_gap_min_m(),
            "must be > 0");
  v.Require(s.encounter_gap_max_m() >= s.encounter_gap_min_m(), "scenario.encounter_gap_max_m",
            s.encounter_gap_max_m(), "must be >= scenario.encounter_gap_min_m");
  v.Require(s.suite_fraction() >= 0 && s.suite_fraction() <= 1, "scenario.suite_fraction",
            s.suite_fraction(), "must be in [0, 1]");
  v.Require(s.suite_density_min() > 0 && s.suite_density_min() <= 10, "scenario.suite_density_min",
            s.suite_density_min(), "must be in (0, 10]");
  v.Require(s.suite_density_max() >= s.suite_density_min() && s.suite_density_max() <= 10,
            "scenario.suite_density_max", s.suite_density_max(),
            "must be in [scenario.suite_density_min, 10]");
  for (int i = 0; i < s.suite_families_size(); ++i) {
    BenchmarkSet set;
    v.RequireStr(BenchmarkSetByName(s.suite_families(i), &set) && set.family != SetFamily::kRandom,
                 "scenario.suite_families[" + std::to_string(i) + "]", s.suite_families(i),
                 "must be one of dense, circle, flows, standing, corridor, clutter, fast, crowd");
  }
  {
    const auto& q = s.suite();
    v.Require(q.path_length_m() >= 2 && q.path_length_m() <= 100, "scenario.suite.path_length_m",
              q.path_length_m(), "must be in [2, 100] m");
    v.Require(q.heading_noise_rad() >= 0 && q.heading_noise_rad() <= 3.1416,
              "scenario.suite.heading_noise_rad", q.heading_noise_rad(), "must be in [0, pi]");
    for (const auto& [name, value] :
         {std::pair<const char*, double>{"dense_meet_fraction", q.dense_meet_fraction()},
          {"dense_along_min", q.dense_along_min()},
          {"dense_along_max", q.dense_along_max()},
          {"flows_head_on_fraction", q.flows_head_on_fraction()}}) {
      v.Require(value >= 0 && value <= 1, std::string("scenario.suite.") + name, value,
                "must be in [0, 1]");
    }
    v.Require(q.dense_along_max() >= q.dense_along_min(), "scenario.suite.dense_along_max",
              q.dense_along_max(), "must be >= dense_along_min");
    v.Require(q.dense_beyond_max_m() >= q.dense_beyond_min_m(), "scenario.suite.dense_beyond_max_m",
              q.dense_beyond_max_m(), "must be >= dense_beyond_min_m");
    v.Require(q.dense_speed_factor() >= 0.1 && q.dense_speed_factor() <= 1,
              "scenario.suite.dense_speed_factor", q.dense_speed_factor(), "must be in [0.1, 1]");
    for (const auto& [name, value] :
         {std::pair<const char*, double>{"dense_lateral_m", q.dense_lateral_m()},
          {"dense_min_approach_m", q.dense_min_approach_m()},
          {"dense_beyond_min_m", q.dense_beyond_min_m()},
          {"dense_beyond_max_m", q.dense_beyond_max_m()},
          {"circle_radius_5_m", q.circle_radius_5_m()},
          {"circle_radius_10_m", q.circle_radius_10_m()},
          {"circle_radius_20_m", q.circle_radius_20_m()},
          {"circle_jitter_m", q.circle_jitter_m()},
          {"flows_lateral_m", q.flows_lateral_m()},
          {"flows_spacing_m", q.flows_spacing_m()},
          {"standing_lateral_m", q.standing_lateral_m()},
          {"corridor_length_m", q.corridor_length_m()},
          {"clutter_band_m", q.clutter_band_m()},
          {"trio_lateral_max_m", q.trio_lateral_max_m()}}) {
      v.Require(value >= 0 && value <= 50, std::string("scenario.suite.") + name, value,
                "must be in [0, 50] m");
    }
    v.Require(
        q.circle_radius_5_m() >= 1 && q.circle_radius_10_m() >= 1 && q.circle_radius_20_m() >= 1,
        "scenario.suite.circle_radius_5_m", q.circle_radius_5_m(),
        "every circle radius must be >= 1 m");
    v.Require(q.corridor_width_min_m() >= 1 && q.corridor_width_min_m() <= 20,
              "scenario.suite.corridor_width_min_m", q.corridor_width_min_m(),
              "must be in [1, 20] m");
    v.Require(
        q.corridor_width_max_m() >= q.corridor_width_min_m() && q.corridor_width_max_m() <= 20,
        "scenario.suite.corridor_width_max_m", q.corridor_width_max_m(),
        "must be in [corridor_width_min_m, 20] m");
    v.Require(q.clutter_min_size_m() > 0 && q.clutter_max_size_m() >= q.clutter_min_size_m() &&
                  q.clutter_max_size_m() <= 20,
              "scenario.suite.clutter_max_size_m", q.clutter_max_size_m(),
              "must be in [clutter_min_size_m > 0, 20] m");
    v.Require(q.fast_speed_min_mps() >= 0 && q.fast_speed_max_mps() >= q.fast_speed_min_mps() &&
                  q.fast_speed_max_mps() <= 5,
              "scenario.suite.fast_speed_max_mps", q.fast_speed_max_mps(),
              "must be in [fast_speed_min_mps >= 0, 5] m/s");
    for (const auto& [name, value] : {std::pair<const char*, int>{"flows_groups", q.flows_groups()},
                                      {"standing_units", q.standing_units()},
                                      {"corridor_walkers", q.corridor_walkers()},
                                      {"corridor_standing", q.corridor_standing()},
                                      {"clutter_obstacles", q.clutter_obstacles()},
                                      {"clutter_walkers", q.clutter_walkers()},
                                      {"fast_walkers", q.fast_walkers()}}) {
      v.Require(value >= 0 && value <= 100, std::string("scenario.suite.") + name, value,
                "must be in [0, 100]");
    }
  }
  v.Require(s.spawn_clearance_factor() >= 0, "scenario.spawn_clearance_factor",
            s.spawn_clearance_factor(), "must be >= 0");
  v.Require(c.eval_goal_radius_m() >= 0, "eval_goal_radius_m", c.eval_goal_radius_m(),
            "must be >= 0");
  const auto& cu = c.curriculum();
  for (int i = 0; i < cu.stage_humans_size(); ++i) {
    v.Require(cu.stage_humans(i) >= 0 && cu.stage_humans(i) <= 200,
              "curriculum.stage_humans[" + std::to_string(i) + "]", cu.stage_humans(i),
              "must be in [0, 200]");
  }
  v.Require(cu.window_episodes() >= 1, "curriculum.window_episodes", cu.window_episodes(),
            "must be >= 1");
  v.Require(cu.demote_threshold() <= cu.promote_threshold(), "curriculum.demote_threshold",
            cu.demote_threshold(), "must be <= promote_threshold");
  return v.status();
}

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

int Model::ClassIndex(const std::string& name) const {
  for (size_t i = 0; i < classes.size(); ++i) {
    if (classes[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

std::vector<config::PedestrianClass> DefaultClasses() {
  std::vector<config::PedestrianClass> out(3);
  const char* names[] = {"adult", "child", "elder"};
  const double speed[] = {0.6, 0.4, 0.1};
  const double radius[] = {0.32, 0.25, 0.30};
  const double zone[] = {1.0, 1.2, 1.5};
  for (int i = 0; i < 3; ++i) {
    out[i].set_name(names[i]);
    out[i].set_id(i);
    out[i].set_desired_speed_mps(speed[i]);
    out[i].set_radius_m(radius[i]);
    out[i].set_static_zone_m(zone[i]);
  }
  return out;
}

Status BuildModel(const config::EnvConfig& cfg_in, const std::string& source, Model* out) {
  config::EnvConfig cfg = cfg_in;
  if (cfg.pedestrians().classes_size() == 0) {
    for (const auto& k : DefaultClasses()) *cfg.mutable_pedestrians()->add_classes() = k;
  }
  if (cfg.curriculum().stage_humans_size() == 0) {
    for (int n : {7, 10, 11, 12, 13, 14, 15}) cfg.mutable_curriculum()->add_stage_humans(n);
  }
  NAVSAFE_RETURN_IF_ERROR(Validate(cfg, source));
  Model m;
  m.cfg = cfg;
  for (const auto& k : cfg.pedestrians().classes()) {
    PedClass pc;
    pc.name = k.name();
    pc.id = k.id();
    pc.desired_speed_mps = k.desired_speed_mps();
    pc.radius_m = k.radius_m();
    pc.static_zone_m = k.static_zone_m();
    pc.reward_zone_m = k.has_reward_zone_m() ? k.reward_zone_m() : k.static_zone_m();
    m.classes.push_back(pc);
  }
  m.lidar.num_beams = cfg.lidar().num_beams();
  m.lidar.range_max_m = cfg.lidar().range_max_m();
  m.lidar.first_beam_rad = cfg.lidar().first_beam_rad();
  m.lidar.noise_std_m = cfg.lidar().noise_std_m();
  m.lidar.dropout_prob = cfg.lidar().dropout_prob();
  *out = std::move(m);
  return Status::Ok();
}

namespace {

// Clears in `dst` every repeated field that `src` sets, at any depth.
void ClearListsSetIn(const Message& src, Message* dst) {
  const Reflection* rs = src.GetReflection();
  std::vector<const FieldDescriptor*> fields;
  rs->ListFields(src, &fields);
  for (const FieldDescriptor* f : fields) {
    if (f->is_repeated()) {
      dst->GetReflection()->ClearField(dst, f);
    } else if (f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
      ClearListsSetIn(rs->GetMessage(src, f), dst->GetReflection()->MutableMessage(dst, f));
    }
  }
}

// Copies every field set in `src` into `dst`: scalars overwrite, messages
// merge recursively, and a repeated field set in `src` replaces `dst`'s (an
// overlay that lists curriculum stages means those stages, not more).
void OverlayMessage(const Message& src, Message* dst) {
  ClearListsSetIn(src, dst);
  dst->MergeFrom(src);
}

Status LoadOneEnvConfig(const std::string& path, config::EnvConfig* out);

}  // namespace

config::EnvConfig BenchmarkEnvOf(const config::EnvConfig& trained) {
  config::EnvConfig env = trained;
  env.mutable_world()->clear_num_static_obstacles();
  env.mutable_world()->clear_num_static_obstacles_min();
  // How SPEC §8 draws an episode, whatever a training overlay changed: the
  // start–goal minimum (7 m), the spawn margins, the pedestrians' speeds.
  env.mutable_scenario()->clear_min_start_goal_m();
  env.mutable_scenario()->clear_wall_margin_m();
  env.mutable_scenario()->clear_spawn_clearance_factor();
  env.mutable_pedestrians()->mutable_social_force()->clear_speed_jitter_std_mps();
  // SPEC §5's zones in the rewards (a training margin taught per class).
  for (auto& k : *env.mutable_pedestrians()->mutable_classes()) k.clear_reward_zone_m();
  return env;
}

void OverlayEnvConfig(const config::EnvConfig& overlay, config::EnvConfig* dst) {
  OverlayMessage(overlay, dst);
}

Status LoadEnvConfig(const std::string& path, config::EnvConfig* out) {
  // "base.pbtxt,overlay.pbtxt,...": each later file overlays the earlier.
  if (path.find(',') != std::string::npos) {
    config::EnvConfig merged;
    bool first = true;
    for (size_t begin = 0; begin <= path.size();) {
      size_t end = path.find(',', begin);
      if (end == std::string::npos) end = path.size();
      const std::string part = path.substr(begin, end - begin);
      begin = end + 1;
      if (part.empty()) return Status::InvalidArgument("'" + path + "': empty config file name");
      config::EnvConfig one;
      NAVSAFE_RETURN_IF_ERROR(LoadOneEnvConfig(part, &one));
      if (first) {
        merged = std::move(one);
        first = false;
      } else {
        OverlayMessage(one, &merged);
      }
    }
    *out = std::move(merged);
    return Status::Ok();
  }
  return LoadOneEnvConfig(path, out);
}

namespace {

Status LoadOneEnvConfig(const std::string& path, config::EnvConfig* out) {
  std::string text;
  NAVSAFE_RETURN_IF_ERROR(ReadWholeFile(path, "config file", kMaxTextFileBytes, &text));
  // A file with nothing but blanks and comments would be every default,
  // i.e. silently the paper profile: refused (a config that wants the
  // defaults says `profile: "paper"`).
  {
    bool content = false;
    bool comment = false;
    for (char ch : text) {
      if (ch == '\n') comment = false;
      if (comment || ch == ' ' || ch == '\t' || ch == '\r' || ch == '\n') continue;
      if (ch == '#') {
        comment = true;
        continue;
      }
      content = true;
      break;
    }
    if (!content) {
      return Status::InvalidArgument(path +
                                     ": the config file is empty (it would silently be every "
                                     "default, the paper profile); write at least "
                                     "profile: \"paper\"");
    }
  }
  config::EnvConfig cfg;
  if (EndsWith(path, ".json")) {
    google::protobuf::util::JsonParseOptions opt;
    opt.ignore_unknown_fields = false;
    auto st = google::protobuf::util::JsonStringToMessage(text, &cfg, opt);
    if (!st.ok()) {
      return Status::InvalidArgument(path + ": JSON: " + std::string(st.message()));
    }
  } else {
    google::protobuf::TextFormat::Parser parser;
    ErrorCollector errors;
    parser.RecordErrorsTo(&errors);
    if (!parser.ParseFromString(text, &cfg)) {
      return Status::InvalidArgument(path + ": " + errors.first);
    }
  }
  // A relative map path is resolved against this file's folder (each file
  // of an overlay list against its own).
  if (!cfg.world().map_yaml().empty() && cfg.world().map_yaml()[0] != '/') {
    const auto slash = path.find_last_of('/');
    const std::string dir = slash == std::string::npos ? "." : path.substr(0, slash);
    cfg.mutable_world()->set_map_yaml(dir + "/" + cfg.world().map_yaml());
  }
  *out = std::move(cfg);
  return Status::Ok();
}

}  // namespace

Status LoadModel(const std::string& path, Model* out) {
  config::EnvConfig cfg;
  NAVSAFE_RETURN_IF_ERROR(LoadEnvConfig(path, &cfg));
  return BuildModel(cfg, path, out);
}

}  // namespace navsafe
