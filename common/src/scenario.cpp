#include "navsafe/common/scenario.h"

#include <google/protobuf/text_format.h>
#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "navsafe/common/file_io.h"
#include "navsafe/common/pedestrians.h"
#include "navsafe/common/rng.h"
#include "navsafe/scenario.pb.h"
#include "scenario_internal.h"

namespace navsafe {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kMaxTries = 500;
// Upper bound on a scenario file's per-human desired speed [m/s] (a runner).
constexpr double kMaxHumanSpeedMps = 5.0;

// Builds the config's static world (arena or map), plus `extra` random
// obstacles drawn from `rng` when asked.
Status BuildWorld(const Model& m, int random_obstacles, Rng* rng,
                  std::shared_ptr<StaticWorld>* out) {
  auto world = std::make_shared<StaticWorld>();
  const auto& w = m.cfg.world();
  if (w.map_yaml().empty()) {
    world->AddArena(w.arena_width_m(), w.arena_height_m());
  } else {
    NAVSAFE_RETURN_IF_ERROR(LoadRosMap(w.map_yaml(), world.get()));
  }
  if (random_obstacles > 0) {
    // Bounds come from the geometry added so far.
    StaticWorld probe;
    if (w.map_yaml().empty()) {
      probe.AddArena(w.arena_width_m(), w.arena_height_m());
    } else {
      NAVSAFE_RETURN_IF_ERROR(LoadRosMap(w.map_yaml(), &probe));
    }
    probe.Build();
    const Vec2 lo = probe.min_corner(), hi = probe.max_corner();
    for (int i = 0; i < random_obstacles; ++i) {
      const double size = rng->Uniform(w.obstacle_min_size_m(), w.obstacle_max_size_m());
      const Vec2 c(rng->Uniform(lo.x + size, hi.x - size), rng->Uniform(lo.y + size, hi.y - size));
      if (rng->Uniform() < 0.5) {
        world->AddCircle(Circle{c, 0.5 * size});
      } else {
        BoxShape b;
        b.center = c;
        b.half_x = 0.5 * size;
        b.half_y = 0.5 * rng->Uniform(w.obstacle_min_size_m(), size);
        b.angle_rad = rng->Uniform(-kPi, kPi);
        world->AddBox(b);
      }
    }
  }
  world->Build();
  *out = std::move(world);
  return Status::Ok();
}

}  // namespace

namespace internal {

// Whether a human of class `cls` may spawn at `p`: clear of the robot's
// start by spawn_clearance_factor × its zone, of the goal by its zone, and
// of the first `n` humans placed (`placed`, `radii`) by their radii.
bool SpawnClear(const Model& m, const Scenario& s, const PedClass& cls, const Vec2& p,
                const std::vector<Vec2>& placed, const std::vector<double>& radii, size_t n) {
  if ((p - s.robot_start).Norm() <
      m.cfg.scenario().spawn_clearance_factor() * cls.static_zone_m + m.cfg.robot().radius_m()) {
    return false;
  }
  if ((p - s.goal).Norm() < cls.static_zone_m) return false;
  for (size_t j = 0; j < n; ++j) {
    if ((p - placed[j]).Norm() <= cls.radius_m + radii[j] + 0.1) return false;
  }
  return true;
}

// Whether a human of class `cls` may stand or walk at `p` as far as the
// geometry goes: outside every solid, and its spawn margin (half the wall
// margin plus its radius) from it.
bool ClearOfGeometry(const Model& m, const Scenario& s, const PedClass& cls, const Vec2& p) {
  Vec2 away;
  const double hmargin = m.cfg.scenario().wall_margin_m() * 0.5 + cls.radius_m;
  return !s.world->PointInsideSolid(p) && s.world->NearestObstacle(p, &away) >= hmargin;
}

// Whether a standing human of class `cls` may be moved to `p`:
// ClearOfGeometry, and SpawnClear of the first `n` humans placed.
bool StandingSpotFree(const Model& m, const Scenario& s, const PedClass& cls, const Vec2& p,
                      const std::vector<Vec2>& placed, const std::vector<double>& radii, size_t n) {
  return ClearOfGeometry(m, s, cls, p) && SpawnClear(m, s, cls, p, placed, radii, n);
}

// A free spot for a standing human of class `cls` in the robot's way: on
// the start–goal segment at 30–70 % of its length, up to 0.5 m to either
// side, clear of the robot's start (spawn clearance), the goal and the
// humans placed before it (the last of `placed` is this human itself).
bool SpotOnPath(const Model& m, const Scenario& s, const PedClass& cls,
                const std::vector<Vec2>& placed, const std::vector<double>& radii, Rng* rng,
                Vec2* out) {
  const Vec2 d = s.goal - s.robot_start;
  const double len = d.Norm();
  if (len <= 0.0) return false;
  const Vec2 dir = d * (1.0 / len);
  const Vec2 left(-dir.y, dir.x);
  for (int t = 0; t < 20; ++t) {
    const Vec2 p =
        s.robot_start + dir * (len * rng->Uniform(0.3, 0.7)) + left * rng->Uniform(-0.5, 0.5);
    if (!StandingSpotFree(m, s, cls, p, placed, radii, placed.size() - 1)) continue;
    *out = p;
    return true;
  }
  return false;
}

// With probability standing_pair_fraction (its own stream of the episode
// seed), makes two humans of different classes stand side by side across
// the robot's start–goal segment, the gap between them near the path. Each
// spot must be free and clear of the robot's start, the goal and the other
// humans; after a few tries that fail the humans stay as they were.
void MaybeStandPairOnPath(const Model& m, uint64_t seed, Scenario* s) {
  const auto& gen = m.cfg.scenario();
  if (!(gen.standing_pair_fraction() > 0.0) || s->humans.size() < 2) return;
  Rng rng(MixSeed(seed, 0x9a17ULL));
  if (rng.Uniform() >= gen.standing_pair_fraction()) return;
  const size_t n = s->humans.size();
  const size_t a = rng.UniformInt(uint32_t(n));
  std::vector<size_t> others;
  for (size_t k = 0; k < n; ++k) {
    if (s->humans[k].class_index != s->humans[a].class_index) others.push_back(k);
  }
  if (others.empty()) return;  // one class only: no choice to teach
  const size_t b = others[rng.UniformInt(uint32_t(others.size()))];
  const Vec2 d = s->goal - s->robot_start;
  const double len = d.Norm();
  if (len <= 0.0) return;
  const Vec2 dir = d * (1.0 / len);
  const Vec2 left(-dir.y, dir.x);
  std::vector<Vec2> placed;
  std::vector<double> radii;
  for (size_t k = 0; k < n; ++k) {
    if (k == a || k == b) continue;
    placed.push_back(s->humans[k].start);
    radii.push_back(m.classes[s->humans[k].class_index].radius_m);
  }
  const PedClass& ca = m.classes[s->humans[a].class_index];
  const PedClass& cb = m.classes[s->humans[b].class_index];
  for (int t = 0; t < 20; ++t) {
    const Vec2 mid =
        s->robot_start + dir * (len * rng.Uniform(0.3, 0.7)) +
        left * rng.Uniform(-gen.standing_pair_lateral_max_m(), gen.standing_pair_lateral_max_m());
    const double half =
        0.5 * rng.Uniform(gen.standing_pair_gap_min_m(), gen.standing_pair_gap_max_m());
    const double side = rng.Uniform() < 0.5 ? 1.0 : -1.0;
    const Vec2 pa = mid + left * (side * half), pb = mid - left * (side * half);
    if (!StandingSpotFree(m, *s, ca, pa, placed, radii, placed.size()) ||
        !StandingSpotFree(m, *s, cb, pb, placed, radii, placed.size())) {
      continue;
    }
    for (const auto& [k, p] : {std::pair{a, pa}, std::pair{b, pb}}) {
      HumanSpec& h = s->humans[k];
      h.start = p;
      h.waypoints.assign(1, p);
      h.desired_speed_mps = 0.0;
    }
    return;
  }
}

// With probability cp.share per walking human (its own stream of
// the episode seed), sends the human across the robot's start–goal segment
// first: from a start to one side, through a point on the segment (cp's
// along and lateral ranges) timed to meet the robot there at cp.speed_factor
// of its top speed, to a waypoint beyond; its random waypoints follow (or,
// with cp.shuttle, it walks back and forth). Start and waypoint must be free of the geometry, and
// the start clear of the robot's start, the goal and the other humans;
// after a few tries that fail the human walks as before.
void CrossPaths(const Model& m, const CrossParams& cp, uint64_t seed, Scenario* s) {
  const double share = cp.share;
  if (!(share > 0.0) || s->humans.empty()) return;
  const Vec2 d = s->goal - s->robot_start;
  const double len = d.Norm();
  const double v_robot = m.cfg.robot().v_max_mps();
  if (len <= 0.0 || !(v_robot > 0.0)) return;
  const Vec2 dir = d * (1.0 / len);
  const Vec2 left(-dir.y, dir.x);
  Rng rng(MixSeed(seed, 0xc7055ULL));
  const size_t n = s->humans.size();
  std::vector<Vec2> placed(n);
  std::vector<double> radii(n);
  for (size_t k = 0; k < n; ++k) {
    placed[k] = s->humans[k].start;
    radii[k] = m.classes[s->humans[k].class_index].radius_m;
  }
  for (size_t k = 0; k < n; ++k) {
    HumanSpec& h = s->humans[k];
    const PedClass& cls = m.classes[h.class_index];
    const double v_h = h.desired_speed_mps >= 0.0 ? h.desired_speed_mps : cls.desired_speed_mps;
    if (!(v_h > 0.0) || rng.Uniform() >= share) continue;
    // The others, this human left out (it is being moved).
    std::vector<Vec2> others;
    std::vector<double> others_r;
    for (size_t j = 0; j < n; ++j) {
      if (j == k) continue;
      others.push_back(placed[j]);
      others_r.push_back(radii[j]);
    }
    for (int t = 0; t < 10; ++t) {
      const double f = rng.Uniform(cp.along_min, cp.along_max);
      const Vec2 c =
          s->robot_start + dir * (len * f) + left * rng.Uniform(-cp.lateral_m, cp.lateral_m);
      // The robot turns and slows on its way: it arrives a little later.
      const double t_meet = f * len / (v_robot * cp.speed_factor) * rng.Uniform(0.8, 1.5);
      const double before = std::clamp(v_h * t_meet, cp.min_approach_m, 15.0);
      const double beyond = rng.Uniform(cp.beyond_min_m, cp.beyond_max_m);
      const double side = rng.Uniform() < 0.5 ? 1.0 : -1.0;
      const double a = rng.Uniform(-0.25 * kPi, 0.25 * kPi);
      const Vec2 u = dir * std::sin(a) + left * (side * std::cos(a));  // from c towards the start
      const Vec2 start = c + u * before, wp = c - u * beyond;
      if (!StandingSpotFree(m, *s, cls, start, others, others_r, others.size()) ||
          !ClearOfGeometry(m, *s, cls, wp)) {
        continue;
      }
      h.start = start;
      placed[k] = start;
      if (cp.shuttle) {
        // Back and forth across the robot's way, through the meeting point.
        h.waypoints = {wp, start};
        h.mode = WaypointMode::kLoop;
      } else {
        h.waypoints.insert(h.waypoints.begin(), wp);
      }
      break;
    }
  }
}

Status GenerateImpl(const Model& m, const std::shared_ptr<const StaticWorld>& base_world,
                    int num_humans, bool round_robin, double standing_fraction, uint64_t seed,
                    Scenario* out) {
  Rng rng(MixSeed(seed, 0x5ce7a210ULL));
  const auto& gen = m.cfg.scenario();
  const auto& ped = m.cfg.pedestrians();
  Scenario s;
  s.name = "random";
  int num_obstacles = m.cfg.world().num_static_obstacles();
  const int min_obstacles = m.cfg.world().num_static_obstacles_min();
  if (m.cfg.world().has_num_static_obstacles_min() && min_obstacles < num_obstacles) {
    Rng count_rng(MixSeed(seed, 0x0b57ULL));  // its own stream, as num_humans_min's
    num_obstacles =
        min_obstacles +
        static_cast<int>(count_rng.UniformInt(uint32_t(num_obstacles - min_obstacles + 1)));
  }
  if (num_obstacles > 0 || !base_world) {
    std::shared_ptr<StaticWorld> w;
    NAVSAFE_RETURN_IF_ERROR(BuildWorld(m, num_obstacles, &rng, &w));
    s.world = w;
  } else {
    s.world = base_world;
  }
  const StaticWorld& world = *s.world;
  const double margin = gen.wall_margin_m() + m.cfg.robot().radius_m();

  // Robot start and a goal at least min_start_goal_m away.
  bool ok = false;
  for (int t = 0; t < kMaxTries && !ok; ++t) {
    if (!SampleFreePoint(world, margin, &rng, &s.robot_start)) break;
    for (int u = 0; u < 50 && !ok; ++u) {
      if (!SampleFreePoint(world, margin, &rng, &s.goal)) break;
      ok = (s.goal - s.robot_start).Norm() >= gen.min_start_goal_m();
    }
  }
  if (!ok) return Status::InvalidArgument("scenario generation: no start/goal pair found");
  s.robot_heading_rad = rng.Uniform(-kPi, kPi);

  // Humans: clear of the robot by spawn_clearance_factor × their class zone,
  // of the goal by their zone, and of each other by their radii.
  std::vector<Vec2> placed;
  std::vector<double> radii;
  const int ncls = static_cast<int>(m.classes.size());
  for (int i = 0; i < num_humans; ++i) {
    HumanSpec h;
    h.class_index = round_robin ? i % ncls : static_cast<int>(rng.UniformInt(ncls));
    const PedClass& cls = m.classes[h.class_index];
    const double hmargin = gen.wall_margin_m() * 0.5 + cls.radius_m;
    bool placed_ok = false;
    for (int t = 0; t < kMaxTries && !placed_ok; ++t) {
      Vec2 p;
      if (!SampleFreePoint(world, hmargin, &rng, &p)) break;
      if (!SpawnClear(m, s, cls, p, placed, radii, placed.size())) continue;
      h.start = p;
      placed_ok = true;
    }
    if (!placed_ok) {
      return Status::InvalidArgument("scenario generation: no free spawn for human " +
                                     std::to_string(i));
    }
    placed.push_back(h.start);
    radii.push_back(cls.radius_m);
    // Random waypoints, each ≥ min_sep from the previous one, cycled.
    Vec2 prev = h.start;
    for (int k = 0; k < ped.random_waypoint_count(); ++k) {
      Vec2 wp = prev;
      for (int t = 0; t < kMaxTries; ++t) {
        if (!SampleFreePoint(world, hmargin, &rng, &wp)) break;
        if ((wp - prev).Norm() >= ped.random_waypoint_min_sep_m()) break;
      }
      h.waypoints.push_back(wp);
      prev = wp;
    }
    h.mode = WaypointMode::kLoop;
    // Drawn only when asked, so that the other generators stay as they were.
    if (standing_fraction > 0.0 && rng.Uniform() < standing_fraction) {
      h.desired_speed_mps = 0.0;
      const double on_path = gen.standing_on_path_fraction();
      if (on_path > 0.0 && rng.Uniform() < on_path) {
        Vec2 p;
        if (SpotOnPath(m, s, cls, placed, radii, &rng, &p)) {
          h.start = p;
          placed.back() = p;
        }
      }
      h.waypoints.assign(1, h.start);
    }
    s.humans.push_back(std::move(h));
  }
  *out = std::move(s);
  return Status::Ok();
}

bool PlaceSegment(const StaticWorld& world, double len, double margin, Rng* rng, Scenario* s,
                  Vec2* dir_out) {
  for (int t = 0; t < kMaxTries; ++t) {
    if (!SampleFreePoint(world, margin, rng, &s->robot_start)) return false;
    const double a = rng->Uniform(-kPi, kPi);
    const Vec2 dir(std::cos(a), std::sin(a));
    s->goal = s->robot_start + dir * len;
    const Vec2 lo = world.min_corner() + Vec2(margin, margin);
    const Vec2 hi = world.max_corner() - Vec2(margin, margin);
    Vec2 away;
    if (s->goal.x > lo.x && s->goal.y > lo.y && s->goal.x < hi.x && s->goal.y < hi.y &&
        !world.PointInsideSolid(s->goal) && world.NearestObstacle(s->goal, &away) >= margin) {
      if (dir_out != nullptr) *dir_out = dir;
      return true;
    }
  }
  return false;
}

}  // namespace internal

namespace {

Status CheckPoint(const std::string& path, const std::string& field, bool present,
                  const scenario::Point& p) {
  if (!present || !p.has_x() || !p.has_y()) {
    return Status::InvalidArgument(path + ": field '" + field + "' is missing (needs x and y)");
  }
  if (!std::isfinite(p.x()) || !std::isfinite(p.y())) {
    std::ostringstream os;
    os << path << ": field '" << field << "' = (" << p.x() << ", " << p.y()
       << "): coordinates must be finite";
    return Status::InvalidArgument(os.str());
  }
  return Status::Ok();
}

}  // namespace

using namespace internal;

uint64_t EpisodeSeed(SeedStream stream, uint64_t base_seed, uint64_t index) {
  const uint64_t h = MixSeed(base_seed, index) >> 1;
  return (static_cast<uint64_t>(stream) << 63) | h;
}

SeedStream StreamOfSeed(uint64_t seed) { return static_cast<SeedStream>(seed >> 63); }

Status BuildConfigWorld(const Model& m, std::shared_ptr<const StaticWorld>* out) {
  std::shared_ptr<StaticWorld> w;
  NAVSAFE_RETURN_IF_ERROR(BuildWorld(m, 0, nullptr, &w));
  *out = std::move(w);
  return Status::Ok();
}

Status GenerateRandomScenario(const Model& m, const std::shared_ptr<const StaticWorld>& base_world,
                              int num_humans, uint64_t seed, Scenario* out) {
  const auto& gen = m.cfg.scenario();
  if (gen.suite_fraction() > 0.0) {
    // A curriculum over the crowd suite's families: its own stream, so
    // that with the option off every scenario stays as it was.
    Rng pick(MixSeed(seed, 0x5717eULL));
    if (pick.Uniform() < gen.suite_fraction()) {
      BenchmarkSet set = SuiteBenchmarkSet(SetFamily::kCrowd);
      if (gen.suite_families_size() > 0) {
        const std::string& name =
            gen.suite_families(int(pick.UniformInt(uint32_t(gen.suite_families_size()))));
        if (!BenchmarkSetByName(name, &set) || set.family == SetFamily::kRandom) {
          return Status::InvalidArgument("scenario.suite_families: unknown family \"" + name +
                                         "\"");
        }
      }
      set.density = pick.Uniform(gen.suite_density_min(), gen.suite_density_max());
      return GenerateSuiteScenario(m, base_world, set, seed, out);
    }
  }
  const int lo = m.cfg.scenario().num_humans_min();
  if (lo > 0 && lo < num_humans) {
    // Its own stream: with the option off every scenario stays as it was.
    Rng count_rng(MixSeed(seed, 0xc0a27ULL));
    num_humans = lo + static_cast<int>(count_rng.UniformInt(uint32_t(num_humans - lo + 1)));
  }
  const double empty = m.cfg.scenario().empty_fraction();
  if (empty > 0 && Rng(MixSeed(seed, 0xe3b7ULL)).Uniform() < empty) num_humans = 0;
  NAVSAFE_RETURN_IF_ERROR(GenerateImpl(m, base_world, num_humans,
                                       m.cfg.scenario().classes_round_robin(),
                                       m.cfg.scenario().standing_fraction(), seed, out));
  MaybeStandPairOnPath(m, seed, out);
  CrossPaths(m, CrossParams{m.cfg.scenario().crossing_fraction()}, seed, out);
  return Status::Ok();
}

namespace {

struct NamedSet {
  const char* name;
  BenchmarkSet set;
};

// Every named set, indexed by its id.
const std::vector<NamedSet>& NamedSets() {
  static const std::vector<NamedSet> kSets = {
      {"paper", {7, true, 0.0, 0, SetFamily::kRandom, 1.0}},
      {"hard", {15, false, 0.0, 1, SetFamily::kRandom, 1.0}},
      {"crossing", {7, true, 0.5, 2, SetFamily::kRandom, 1.0}},
      {"dense", {7, true, 0.0, 3, SetFamily::kDense, 1.0}},
      {"circle", {10, true, 0.0, 4, SetFamily::kCircle, 1.0}},
      {"flows", {-1, true, 0.0, 5, SetFamily::kFlows, 1.0}},
      {"standing", {-1, true, 0.0, 6, SetFamily::kStanding, 1.0}},
      {"corridor", {-1, true, 0.0, 7, SetFamily::kCorridor, 1.0}},
      {"clutter", {-1, true, 0.0, 8, SetFamily::kClutter, 1.0}},
      {"fast", {-1, true, 0.0, 9, SetFamily::kFast, 1.0}},
      {"crowd", {-1, true, 0.0, 10, SetFamily::kCrowd, 1.0}},
  };
  return kSets;
}

}  // namespace

BenchmarkSet PaperBenchmarkSet() { return NamedSets()[0].set; }
BenchmarkSet HardBenchmarkSet() { return NamedSets()[1].set; }
BenchmarkSet CrossingBenchmarkSet() { return NamedSets()[2].set; }
BenchmarkSet DenseBenchmarkSet() { return NamedSets()[3].set; }

BenchmarkSet SuiteBenchmarkSet(SetFamily family) {
  for (const NamedSet& n : NamedSets()) {
    if (n.set.family == family) return n.set;
  }
  return PaperBenchmarkSet();
}

bool BenchmarkSetByName(const std::string& name, BenchmarkSet* out) {
  for (const NamedSet& n : NamedSets()) {
    if (name == n.name) {
      *out = n.set;
      return true;
    }
  }
  return false;
}

const char* BenchmarkSetName(int32_t id) {
  const auto& sets = NamedSets();
  return id >= 0 && id < static_cast<int32_t>(sets.size()) ? sets[size_t(id)].name : "unknown";
}

std::string BenchmarkSetNames() {
  std::string out;
  for (const NamedSet& n : NamedSets()) out += (out.empty() ? "" : "|") + std::string(n.name);
  return out;
}

bool IsSuiteSet(const BenchmarkSet& set) {
  return set.family != SetFamily::kRandom && set.family != SetFamily::kDense;
}

std::string BenchmarkSetLabel(const BenchmarkSet& set) {
  const std::string name = BenchmarkSetName(set.id);
  if (set.family == SetFamily::kRandom || set.family == SetFamily::kDense ||
      set.family == SetFamily::kCircle) {
    return (name == "paper" ? std::string("benchmark") : name) + "-" +
           std::to_string(set.num_humans);
  }
  return name;
}

Status GenerateBenchmarkScenario(const Model& m,
                                 const std::shared_ptr<const StaticWorld>& base_world,
                                 const BenchmarkSet& set, uint64_t seed, Scenario* out) {
  if (set.family != SetFamily::kRandom) return GenerateSuiteScenario(m, base_world, set, seed, out);
  NAVSAFE_RETURN_IF_ERROR(
      GenerateImpl(m, base_world, set.num_humans, set.classes_round_robin, 0.0, seed, out));
  CrossPaths(m, CrossParams{set.crossing_fraction}, seed, out);
  out->name = set.num_humans == 7 && set.classes_round_robin ? "benchmark7" : "benchmark";
  return Status::Ok();
}

Status GenerateEncounterScenario(const Model& m,
                                 const std::shared_ptr<const StaticWorld>& base_world,
                                 int class_index, uint64_t seed, Scenario* out) {
  return GenerateEncounterScenario(m, base_world, std::vector<int>{class_index}, seed, out);
}

Status GenerateEncounterScenario(const Model& m,
                                 const std::shared_ptr<const StaticWorld>& base_world,
                                 const std::vector<int>& classes, uint64_t seed, Scenario* out) {
  if (classes.empty() || classes.size() > 3) {
    return Status::InvalidArgument("encounter scenario: needs one, two or three classes");
  }
  for (int c : classes) {
    if (c < 0 || c >= static_cast<int>(m.classes.size())) {
      return Status::InvalidArgument("encounter scenario: class index " + std::to_string(c) +
                                     " out of range");
    }
  }
  if (!base_world) return Status::InvalidArgument("encounter scenario: no world");
  const auto& gen = m.cfg.scenario();
  // The geometry depends on the seed only, never on the class: the episodes
  // of one seed differ in the class of the standing human alone.
  Rng rng(MixSeed(seed, 0xe7c0417eULL));
  Scenario s;
  s.name = classes.size() == 3 ? "trio" : "encounter";
  for (int c : classes) s.name += "_" + m.classes[c].name;
  s.world = base_world;
  const double len = gen.encounter_start_goal_m();
  const double margin = gen.wall_margin_m() + m.cfg.robot().radius_m();
  Vec2 dir;
  if (!PlaceSegment(*s.world, len, margin, &rng, &s, &dir)) {
    return Status::InvalidArgument("encounter scenario: no start/goal pair of " +
                                   std::to_string(len) + " m fits the world");
  }
  s.robot_heading_rad = std::atan2(dir.y, dir.x) + rng.Uniform(-gen.encounter_heading_noise_rad(),
                                                               gen.encounter_heading_noise_rad());
  const double along =
      len * (0.5 + rng.Uniform(-gen.encounter_along_jitter(), gen.encounter_along_jitter()));
  const double side = rng.Uniform(-gen.encounter_lateral_max_m(), gen.encounter_lateral_max_m());
  // Two people stand side by side across the path, the gap between them
  // centred on it: where the robot passes tells whom it gives more room.
  const double gap = rng.Uniform(gen.encounter_gap_min_m(), gen.encounter_gap_max_m());
  const Vec2 left(-dir.y, dir.x);
  // The trio's spots: 30, 50 and 70 % of the path, alternately to either
  // side (which side first, from the seed).
  double trio_lateral[3] = {0, 0, 0};
  if (classes.size() == 3) {
    const double first = rng.Uniform() < 0.5 ? 1.0 : -1.0;
    for (int i = 0; i < 3; ++i) {
      trio_lateral[i] =
          (i % 2 == 0 ? first : -first) * rng.Uniform(0.0, gen.suite().trio_lateral_max_m());
    }
  }
  for (size_t i = 0; i < classes.size(); ++i) {
    HumanSpec h;
    h.class_index = classes[i];
    if (classes.size() == 3) {
      h.start = s.robot_start + dir * (len * (0.3 + 0.2 * double(i))) + left * trio_lateral[i];
      h.waypoints.push_back(h.start);
      h.desired_speed_mps = 0.0;
      s.humans.push_back(std::move(h));
      continue;
    }
    const double offset = classes.size() == 1 ? side : (i == 0 ? 0.5 : -0.5) * gap;
    h.start = s.robot_start + dir * along + left * offset;
    h.waypoints.push_back(h.start);
    h.desired_speed_mps = 0.0;
    s.humans.push_back(std::move(h));
  }
  *out = std::move(s);
  return Status::Ok();
}

Status LoadScenarioFile(const Model& m, const std::string& path, Scenario* out) {
  std::string text;
  NAVSAFE_RETURN_IF_ERROR(ReadWholeFile(path, "scenario file", kMaxTextFileBytes, &text));
  scenario::Scenario pb;
  const bool json = path.size() >= 5 && path.compare(path.size() - 5, 5, ".json") == 0;
  if (json) {
    auto st = google::protobuf::util::JsonStringToMessage(text, &pb);
    if (!st.ok()) return Status::InvalidArgument(path + ": JSON: " + std::string(st.message()));
  } else if (!google::protobuf::TextFormat::ParseFromString(text, &pb)) {
    return Status::InvalidArgument(path + ": text-format parse error");
  }
  Scenario s;
  s.name = pb.name().empty() ? path : pb.name();
  if (!pb.has_robot()) return Status::InvalidArgument(path + ": field 'robot' is missing");
  NAVSAFE_RETURN_IF_ERROR(
      CheckPoint(path, "robot.start", pb.robot().has_start(), pb.robot().start()));
  NAVSAFE_RETURN_IF_ERROR(CheckPoint(path, "robot.goal", pb.robot().has_goal(), pb.robot().goal()));
  if (!std::isfinite(pb.robot().heading_rad())) {
    return Status::InvalidArgument(path + ": field 'robot.heading_rad' must be finite");
  }
  if (pb.max_steps() < 0) {
    return Status::InvalidArgument(
        path + ": field 'max_steps' = " + std::to_string(pb.max_steps()) + ": must be >= 0");
  }
  s.robot_start = Vec2(pb.robot().start().x(), pb.robot().start().y());
  s.goal = Vec2(pb.robot().goal().x(), pb.robot().goal().y());
  s.robot_heading_rad = pb.robot().heading_rad();
  s.max_steps = pb.max_steps();

  // Caps (every human is simulated each step, every obstacle is a Box2D
  // fixture): as many humans as scenario.num_humans may ask for.
  constexpr int kMaxScenarioHumans = 200;
  constexpr int kMaxScenarioObstacles = 1000;
  if (pb.humans_size() > kMaxScenarioHumans) {
    return Status::InvalidArgument(path + ": field 'humans' has " +
                                   std::to_string(pb.humans_size()) + " entries: at most " +
                                   std::to_string(kMaxScenarioHumans));
  }
  if (pb.obstacles_size() > kMaxScenarioObstacles) {
    return Status::InvalidArgument(path + ": field 'obstacles' has " +
                                   std::to_string(pb.obstacles_size()) + " entries: at most " +
                                   std::to_string(kMaxScenarioObstacles));
  }
  auto world = std::make_shared<StaticWorld>();
  if (!pb.map_yaml().empty()) {
    std::string map = pb.map_yaml();
    if (map[0] != '/') {
      const auto slash = path.find_last_of('/');
      map = (slash == std::string::npos ? std::string(".") : path.substr(0, slash)) + "/" + map;
    }
    Status st = LoadRosMap(map, world.get());
    if (!st.ok()) return Status::InvalidArgument(path + ": field 'map_yaml': " + st.message());
  } else if (!m.cfg.world().map_yaml().empty()) {
    NAVSAFE_RETURN_IF_ERROR(LoadRosMap(m.cfg.world().map_yaml(), world.get()));
  } else {
    world->AddArena(m.cfg.world().arena_width_m(), m.cfg.world().arena_height_m());
  }
  for (int i = 0; i < pb.obstacles_size(); ++i) {
    const auto& o = pb.obstacles(i);
    const std::string f = "obstacles[" + std::to_string(i) + "]";
    if (!std::isfinite(o.x()) || !std::isfinite(o.y()) || !std::isfinite(o.angle_rad()) ||
        !std::isfinite(o.size_x_m()) || !std::isfinite(o.size_y_m()) ||
        !std::isfinite(o.radius_m())) {
      return Status::InvalidArgument(path + ": field '" + f + "': values must be finite");
    }
    if (o.radius_m() > 0) {
      world->AddCircle(Circle{Vec2(o.x(), o.y()), o.radius_m()});
    } else if (o.size_x_m() > 0 && o.size_y_m() > 0) {
      BoxShape b;
      b.center = Vec2(o.x(), o.y());
      b.half_x = 0.5 * o.size_x_m();
      b.half_y = 0.5 * o.size_y_m();
      b.angle_rad = o.angle_rad();
      world->AddBox(b);
    } else {
      return Status::InvalidArgument(path + ": field '" + f +
                                     "': needs radius_m > 0 or size_x_m, size_y_m > 0");
    }
  }
  world->Build();
  s.world = world;
  // Positions the geometry makes impossible: a robot that starts in contact
  // with a wall or an obstacle (a collision at its first step), a goal or a
  // person inside a solid or outside the world.
  const auto where = [](const Vec2& p) {
    std::ostringstream os;
    os << "(" << p.x << ", " << p.y << ")";
    return os.str();
  };
  const auto outside = [&](const Vec2& p) {
    const Vec2 lo = world->min_corner(), hi = world->max_corner();
    return p.x < lo.x || p.y < lo.y || p.x > hi.x || p.y > hi.y;
  };
  if (outside(s.robot_start) || world->DiscOverlaps(s.robot_start, m.cfg.robot().radius_m())) {
    return Status::InvalidArgument(path + ": field 'robot.start' = " + where(s.robot_start) +
                                   ": the robot (radius " +
                                   std::to_string(m.cfg.robot().radius_m()) +
                                   " m) would start outside the world or touching its geometry");
  }
  if (outside(s.goal) || world->PointInsideSolid(s.goal)) {
    return Status::InvalidArgument(path + ": field 'robot.goal' = " + where(s.goal) +
                                   ": outside the world or inside an obstacle");
  }
  const double goal_radius = std::max(m.cfg.scenario().goal_radius_m(), m.cfg.eval_goal_radius_m());
  if ((s.goal - s.robot_start).Norm() < goal_radius) {
    return Status::InvalidArgument(path + ": field 'robot.goal' = " + where(s.goal) +
                                   ": within the goal radius (" + std::to_string(goal_radius) +
                                   " m) of the robot's start: the episode would end at once");
  }

  for (int i = 0; i < pb.humans_size(); ++i) {
    const auto& h = pb.humans(i);
    const std::string f = "humans[" + std::to_string(i) + "]";
    HumanSpec hs;
    hs.class_index = m.ClassIndex(h.class_name());
    if (hs.class_index < 0) {
      return Status::InvalidArgument(path + ": field '" + f + ".class_name' = \"" + h.class_name() +
                                     "\": unknown class");
    }
    NAVSAFE_RETURN_IF_ERROR(CheckPoint(path, f + ".start", h.has_start(), h.start()));
    hs.start = Vec2(h.start().x(), h.start().y());
    if (outside(hs.start) || world->PointInsideSolid(hs.start)) {
      return Status::InvalidArgument(path + ": field '" + f + ".start' = " + where(hs.start) +
                                     ": outside the world or inside an obstacle");
    }
    const double touch = m.cfg.robot().radius_m() + m.classes[size_t(hs.class_index)].radius_m;
    if ((hs.start - s.robot_start).Norm() < touch) {
      return Status::InvalidArgument(path + ": field '" + f + ".start' = " + where(hs.start) +
                                     ": the person's body overlaps the robot at its start (a "
                                     "collision before the first step)");
    }
    for (int k = 0; k < h.waypoints_size(); ++k) {
      NAVSAFE_RETURN_IF_ERROR(
          CheckPoint(path, f + ".waypoints[" + std::to_string(k) + "]", true, h.waypoints(k)));
      hs.waypoints.emplace_back(h.waypoints(k).x(), h.waypoints(k).y());
    }
    hs.mode = static_cast<WaypointMode>(h.mode());
    if (h.has_desired_speed_mps()) {
      const double v = h.desired_speed_mps();
      if (!std::isfinite(v) || v < 0.0 || v > kMaxHumanSpeedMps) {
        std::ostringstream os;
        os << path << ": field '" << f << ".desired_speed_mps' = " << v << ": must be in [0, "
           << kMaxHumanSpeedMps << "]";
        return Status::InvalidArgument(os.str());
      }
      hs.desired_speed_mps = v;
      // A person standing still needs no waypoints: its start is its target.
      if (v == 0.0 && hs.waypoints.empty()) hs.waypoints.push_back(hs.start);
    }
    if (hs.waypoints.empty() && hs.mode != WaypointMode::kRandom) {
      return Status::InvalidArgument(path + ": field '" + f +
                                     ".waypoints' is empty (needed unless mode is RANDOM)");
    }
    s.humans.push_back(std::move(hs));
  }
  *out = std::move(s);
  return Status::Ok();
}

}  // namespace navsafe
