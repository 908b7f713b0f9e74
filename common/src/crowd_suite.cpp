// The dense set and the crowd suite's families (docs/scenarios.md, "The
// crowd suite"): seeded generators of scenes where people matter. Each is
// deterministic in its seed; every random draw comes from streams of it.
#include <algorithm>
#include <cmath>
#include <string>

#include "navsafe/common/pedestrians.h"
#include "navsafe/common/rng.h"
#include "scenario_internal.h"

namespace navsafe {
namespace internal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kTries = 40;
// Static walls and boxes of the corridor family [m].
constexpr double kWallThickness = 0.4;

// A count scaled by the set's density, at least one.
int Scaled(int count, double density) {
  return std::max(1, static_cast<int>(std::lround(count * density)));
}

// The parts of a suite episode every family shares: the straight segment
// and the robot's heading, in the world `s->world`.
struct Frame {
  Vec2 dir, left;
  double len = 0.0;
  Vec2 At(double along, double lateral, const Vec2& origin) const {
    return origin + dir * along + left * lateral;
  }
};

Status PlaceFrame(const Model& m, double len, Rng* rng, Scenario* s, Frame* f) {
  const double margin = m.cfg.scenario().wall_margin_m() + m.cfg.robot().radius_m();
  if (!PlaceSegment(*s->world, len, margin, rng, s, &f->dir)) {
    return Status::InvalidArgument("suite scenario: no start/goal pair of " + std::to_string(len) +
                                   " m fits the world");
  }
  f->len = len;
  f->left = Vec2(-f->dir.y, f->dir.x);
  const double noise = m.cfg.scenario().suite().heading_noise_rad();
  s->robot_heading_rad = std::atan2(f->dir.y, f->dir.x) + rng->Uniform(-noise, noise);
  return Status::Ok();
}

// The humans placed so far, for the spawn rules.
struct Placed {
  std::vector<Vec2> at;
  std::vector<double> radii;
  void Add(const Vec2& p, double r) {
    at.push_back(p);
    radii.push_back(r);
  }
};

// Whether `p` lies inside the world's bounds with `margin` to spare.
bool InBounds(const StaticWorld& w, const Vec2& p, double margin) {
  const Vec2 lo = w.min_corner(), hi = w.max_corner();
  return p.x > lo.x + margin && p.y > lo.y + margin && p.x < hi.x - margin && p.y < hi.y - margin;
}

int ClassOf(const Model& m, int i) { return i % static_cast<int>(m.classes.size()); }

// Walkers with random routes over the whole world, spawned as the random
// episodes spawn them (GenerateImpl's rules), classes round-robin from
// `first_index`.
void AddRandomWalkers(const Model& m, int n, int first_index, Rng* rng, Placed* placed,
                      Scenario* s) {
  const auto& ped = m.cfg.pedestrians();
  for (int i = 0; i < n; ++i) {
    HumanSpec h;
    h.class_index = ClassOf(m, first_index + i);
    const PedClass& cls = m.classes[h.class_index];
    const double hmargin = m.cfg.scenario().wall_margin_m() * 0.5 + cls.radius_m;
    bool ok = false;
    for (int t = 0; t < 200 && !ok; ++t) {
      Vec2 p;
      if (!SampleFreePoint(*s->world, hmargin, rng, &p)) break;
      ok = SpawnClear(m, *s, cls, p, placed->at, placed->radii, placed->at.size());
      if (ok) h.start = p;
    }
    if (!ok) continue;
    Vec2 prev = h.start;
    for (int k = 0; k < ped.random_waypoint_count(); ++k) {
      Vec2 wp = prev;
      for (int t = 0; t < 100; ++t) {
        if (!SampleFreePoint(*s->world, hmargin, rng, &wp)) break;
        if ((wp - prev).Norm() >= ped.random_waypoint_min_sep_m()) break;
      }
      h.waypoints.push_back(wp);
      prev = wp;
    }
    placed->Add(h.start, cls.radius_m);
    s->humans.push_back(std::move(h));
  }
}

// circle: CrowdNav's circle crossing, centred on the path's middle.
Status CircleCrossing(const Model& m, int humans, uint64_t seed, Scenario* s) {
  const auto& cfg = m.cfg.scenario().suite();
  // The radius per crowd size, linear between 5, 10 and 20 (clamped).
  const double n = std::clamp(double(humans), 5.0, 20.0);
  const double radius =
      n <= 10.0 ? cfg.circle_radius_5_m() +
                      (n - 5.0) / 5.0 * (cfg.circle_radius_10_m() - cfg.circle_radius_5_m())
                : cfg.circle_radius_10_m() +
                      (n - 10.0) / 10.0 * (cfg.circle_radius_20_m() - cfg.circle_radius_10_m());
  Rng rng(MixSeed(seed, 0xc1c1eULL));
  Frame f;
  NAVSAFE_RETURN_IF_ERROR(PlaceFrame(m, 2.0 * radius, &rng, s, &f));
  const Vec2 centre = (s->robot_start + s->goal) * 0.5;
  const double jitter = cfg.circle_jitter_m();
  Placed placed;
  for (int i = 0; i < humans; ++i) {
    HumanSpec h;
    h.class_index = ClassOf(m, i);
    const PedClass& cls = m.classes[h.class_index];
    for (int t = 0; t < 200; ++t) {
      const double a = rng.Uniform(-kPi, kPi);
      const Vec2 on(std::cos(a), std::sin(a));
      const Vec2 p = centre + on * radius +
                     Vec2(rng.Uniform(-jitter, jitter), rng.Uniform(-jitter, jitter)) * 0.5;
      const Vec2 target = centre - on * radius +
                          Vec2(rng.Uniform(-jitter, jitter), rng.Uniform(-jitter, jitter)) * 0.5;
      if (!StandingSpotFree(m, *s, cls, p, placed.at, placed.radii, placed.at.size()) ||
          !ClearOfGeometry(m, *s, cls, target)) {
        continue;
      }
      h.start = p;
      // Across the circle and back, as long as the episode lasts.
      h.waypoints = {target, p};
      placed.Add(p, cls.radius_m);
      s->humans.push_back(std::move(h));
      break;
    }
  }
  s->name = "circle" + std::to_string(humans);
  return Status::Ok();
}

// flows: groups walking together along the robot's way.
Status Flows(const Model& m, double density, uint64_t seed, Scenario* s) {
  const auto& cfg = m.cfg.scenario().suite();
  Rng rng(MixSeed(seed, 0xf10e5ULL));
  Frame f;
  NAVSAFE_RETURN_IF_ERROR(PlaceFrame(m, cfg.path_length_m(), &rng, s, &f));
  const int groups = Scaled(cfg.flows_groups(), density);
  Placed placed;
  int index = 0;
  for (int g = 0; g < groups; ++g) {
    const int size = 2 + static_cast<int>(rng.UniformInt(3));
    const bool head_on = rng.Uniform() < cfg.flows_head_on_fraction();
    for (int t = 0; t < kTries; ++t) {
      const double lateral = rng.Uniform(-cfg.flows_lateral_m(), cfg.flows_lateral_m());
      // Head-on groups come from the goal's end; overtaking ones walk ahead.
      const double along =
          head_on ? rng.Uniform(0.6 * f.len, f.len + 3.0) : rng.Uniform(0.15 * f.len, 0.5 * f.len);
      // They turn up to 4 m past the way's end, inside the world.
      double end = head_on ? -4.0 : f.len + 4.0;
      for (int k = 0; k < 8; ++k) {
        const Vec2 e = f.At(end, lateral, s->robot_start);
        if (InBounds(*s->world, e, 1.5) && !s->world->PointInsideSolid(e)) break;
        end += head_on ? 1.0 : -1.0;
      }
      std::vector<HumanSpec> members;
      double speed = 1e9;
      bool ok = true;
      Placed trial = placed;
      for (int k = 0; k < size && ok; ++k) {
        HumanSpec h;
        h.class_index = ClassOf(m, index + k);
        const PedClass& cls = m.classes[h.class_index];
        speed = std::min(speed, cls.desired_speed_mps);
        const double side = (k - 0.5 * (size - 1)) * cfg.flows_spacing_m();
        const double jitter = rng.Uniform(-0.2, 0.2);
        h.start = f.At(along + jitter, lateral + side, s->robot_start);
        const Vec2 to = f.At(end + jitter, lateral + side, s->robot_start);
        ok = StandingSpotFree(m, *s, cls, h.start, trial.at, trial.radii, trial.at.size()) &&
             ClearOfGeometry(m, *s, cls, to) && InBounds(*s->world, to, 0.5);
        h.waypoints = {to, h.start};
        trial.Add(h.start, cls.radius_m);
        members.push_back(std::move(h));
      }
      if (!ok) continue;
      // A group walks at the pace of its slowest member.
      for (HumanSpec& h : members) {
        h.desired_speed_mps = speed;
        s->humans.push_back(std::move(h));
      }
      placed = trial;
      index += size;
      break;
    }
  }
  s->name = "flows";
  return Status::Ok();
}

// standing: people standing alone, in pairs and in groups, on and beside
// the path.
Status Standing(const Model& m, double density, uint64_t seed, Scenario* s) {
  const auto& cfg = m.cfg.scenario().suite();
  Rng rng(MixSeed(seed, 0x57a2dULL));
  Frame f;
  NAVSAFE_RETURN_IF_ERROR(PlaceFrame(m, cfg.path_length_m(), &rng, s, &f));
  const int units = Scaled(cfg.standing_units(), density);
  Placed placed;
  int index = 0;
  for (int u = 0; u < units; ++u) {
    const int kind = static_cast<int>(rng.UniformInt(3));  // 0 alone, 1 pair, 2 group
    const int size = kind == 0 ? 1 : kind == 1 ? 2 : 3 + static_cast<int>(rng.UniformInt(2));
    for (int t = 0; t < kTries; ++t) {
      const Vec2 centre =
          f.At(rng.Uniform(0.2, 0.8) * f.len,
               rng.Uniform(-cfg.standing_lateral_m(), cfg.standing_lateral_m()), s->robot_start);
      const double ring = kind == 1 ? 0.5 * rng.Uniform(0.8, 1.2) : rng.Uniform(0.6, 0.9);
      const double phase = rng.Uniform(-kPi, kPi);
      std::vector<HumanSpec> members;
      Placed trial = placed;
      bool ok = true;
      for (int k = 0; k < size && ok; ++k) {
        HumanSpec h;
        h.class_index = ClassOf(m, index + k);
        const PedClass& cls = m.classes[h.class_index];
        const double a = phase + 2.0 * kPi * k / size;
        h.start = size == 1 ? centre : centre + Vec2(std::cos(a), std::sin(a)) * ring;
        ok = StandingSpotFree(m, *s, cls, h.start, trial.at, trial.radii, trial.at.size());
        h.waypoints = {h.start};
        h.desired_speed_mps = 0.0;
        trial.Add(h.start, cls.radius_m);
        members.push_back(std::move(h));
      }
      if (!ok) continue;
      for (HumanSpec& h : members) s->humans.push_back(std::move(h));
      placed = trial;
      index += size;
      break;
    }
  }
  s->name = "standing";
  return Status::Ok();
}

// A wall of `length` m centred at `c` along `along` (a unit vector).
BoxShape Wall(const Vec2& c, const Vec2& along, double length) {
  BoxShape b;
  b.center = c;
  b.half_x = 0.5 * length;
  b.half_y = 0.5 * kWallThickness;
  b.angle_rad = std::atan2(along.y, along.x);
  return b;
}

// corridor: a corridor along the path or a wall across it with a doorway.
Status Corridor(const Model& m, double density, uint64_t seed, Scenario* s) {
  const auto& cfg = m.cfg.scenario().suite();
  Rng rng(MixSeed(seed, 0xc022dULL));
  Frame f;
  // The frame is placed in the open arena first; the walls follow it.
  NAVSAFE_RETURN_IF_ERROR(PlaceFrame(m, cfg.path_length_m(), &rng, s, &f));
  const Vec2 mid = (s->robot_start + s->goal) * 0.5;
  const double width = rng.Uniform(cfg.corridor_width_min_m(), cfg.corridor_width_max_m());
  const double half_w = 0.5 * width;
  const bool doorway = rng.Uniform() < 0.5;
  // The doorway's centre lies up to 0.3 m to either side of the path.
  const double door_offset = doorway ? rng.Uniform(-0.3, 0.3) : 0.0;
  const double length = cfg.corridor_length_m();
  auto world = std::make_shared<StaticWorld>();
  const auto& w = m.cfg.world();
  world->AddArena(w.arena_width_m(), w.arena_height_m());
  if (!w.map_yaml().empty()) {
    return Status::InvalidArgument("suite scenario corridor: needs the empty arena, not a map");
  }
  const double t = 0.5 * kWallThickness;
  if (doorway) {
    // Two wall pieces across the path, the doorway between them.
    const double piece = 0.5 * length;
    for (double side : {1.0, -1.0}) {
      const Vec2 c = mid + f.left * (door_offset + side * (half_w + 0.5 * piece));
      world->AddBox(Wall(c, f.left, piece));
    }
  } else {
    for (double side : {1.0, -1.0})
      world->AddBox(Wall(mid + f.left * (side * (half_w + t)), f.dir, length));
  }
  world->Build();
  s->world = world;
  Placed placed;
  int index = 0;
  // Walkers through it, both ways, and people standing in it.
  // Some passages are empty when the robot gets there: the walkers' count is
  // drawn in [0, scaled count].
  const int walkers =
      static_cast<int>(rng.UniformInt(uint32_t(Scaled(cfg.corridor_walkers(), density) + 1)));
  const int standing = Scaled(cfg.corridor_standing(), density);
  for (int i = 0; i < walkers; ++i) {
    HumanSpec h;
    h.class_index = ClassOf(m, index);
    const PedClass& cls = m.classes[h.class_index];
    const double room =
        std::max(0.0, half_w - 0.5 * m.cfg.scenario().wall_margin_m() - cls.radius_m);
    for (int k = 0; k < kTries; ++k) {
      // People keep to one side of a passage (which side, per walker).
      const double lane =
          door_offset + (rng.Uniform() < 0.5 ? 1.0 : -1.0) * rng.Uniform(0.5 * room, room);
      // They turn 3 m past the passage's ends, and start anywhere on the way.
      const double reach = 0.5 * length + 3.0;
      const bool forward = rng.Uniform() < 0.5;
      const Vec2 a = mid + f.dir * (forward ? -reach : reach) + f.left * lane;
      const Vec2 b = mid + f.dir * (forward ? reach : -reach) + f.left * lane;
      const double at = rng.Uniform(0.1, 0.9);
      const Vec2 p = a + (b - a) * at;
      if (!StandingSpotFree(m, *s, cls, p, placed.at, placed.radii, placed.at.size()) ||
          !ClearOfGeometry(m, *s, cls, a) || !ClearOfGeometry(m, *s, cls, b)) {
        continue;
      }
      h.start = p;
      // Through the passage to its far end, back, and again.
      h.waypoints = {b, a};
      placed.Add(p, cls.radius_m);
      s->humans.push_back(std::move(h));
      ++index;
      break;
    }
  }
  for (int i = 0; i < standing; ++i) {
    HumanSpec h;
    h.class_index = ClassOf(m, index);
    const PedClass& cls = m.classes[h.class_index];
    // People stand against a wall, leaving the passage's middle free.
    const double off = half_w - cls.radius_m - 0.15;
    for (int k = 0; k < kTries; ++k) {
      const double side = rng.Uniform() < 0.5 ? 1.0 : -1.0;
      Vec2 p;
      if (doorway) {
        // Beside the doorway, against either face of the wall.
        p = mid + f.left * (door_offset + side * (half_w + rng.Uniform(0.3, 1.5))) +
            f.dir * ((rng.Uniform() < 0.5 ? 1.0 : -1.0) * (t + cls.radius_m + 0.15));
      } else {
        p = mid + f.left * (side * off) + f.dir * rng.Uniform(-0.4 * length, 0.4 * length);
      }
      if (s->world->DiscOverlaps(p, cls.radius_m) ||
          !SpawnClear(m, *s, cls, p, placed.at, placed.radii, placed.at.size())) {
        continue;
      }
      h.start = p;
      h.waypoints = {p};
      h.desired_speed_mps = 0.0;
      placed.Add(p, cls.radius_m);
      s->humans.push_back(std::move(h));
      ++index;
      break;
    }
  }
  s->name = doorway ? "doorway" : "corridor";
  return Status::Ok();
}

// clutter: random boxes and discs near the path, with walkers crossing it.
Status Clutter(const Model& m, double density, uint64_t seed, Scenario* s) {
  const auto& cfg = m.cfg.scenario().suite();
  const auto& w = m.cfg.world();
  if (!w.map_yaml().empty()) {
    return Status::InvalidArgument("suite scenario clutter: needs the empty arena, not a map");
  }
  Rng rng(MixSeed(seed, 0xc1a77ULL));
  Frame f;
  NAVSAFE_RETURN_IF_ERROR(PlaceFrame(m, cfg.path_length_m(), &rng, s, &f));
  auto world = std::make_shared<StaticWorld>();
  world->AddArena(w.arena_width_m(), w.arena_height_m());
  const int obstacles = Scaled(cfg.clutter_obstacles(), density);
  const double keep = m.cfg.robot().radius_m() + m.cfg.scenario().wall_margin_m();
  for (int i = 0; i < obstacles; ++i) {
    for (int k = 0; k < kTries; ++k) {
      const double size = rng.Uniform(cfg.clutter_min_size_m(), cfg.clutter_max_size_m());
      const Vec2 c = f.At(rng.Uniform(0.1, 0.9) * f.len,
                          rng.Uniform(-cfg.clutter_band_m(), cfg.clutter_band_m()), s->robot_start);
      // The robot's start and goal stay free.
      if ((c - s->robot_start).Norm() < 0.5 * size * std::sqrt(2.0) + keep ||
          (c - s->goal).Norm() < 0.5 * size * std::sqrt(2.0) + keep ||
          !InBounds(*s->world, c, size)) {
        continue;
      }
      if (rng.Uniform() < 0.5) {
        world->AddCircle(Circle{c, 0.5 * size});
      } else {
        BoxShape b;
        b.center = c;
        b.half_x = 0.5 * size;
        b.half_y = 0.5 * rng.Uniform(cfg.clutter_min_size_m(), size);
        b.angle_rad = rng.Uniform(-kPi, kPi);
        world->AddBox(b);
      }
      break;
    }
  }
  world->Build();
  s->world = world;
  Placed placed;
  AddRandomWalkers(m, Scaled(cfg.clutter_walkers(), density), 0, &rng, &placed, s);
  CrossPaths(m, CrossParams{1.0, 0.2, 0.8, 0.5, false}, seed, s);
  s->name = "clutter";
  return Status::Ok();
}

// fast: fast walkers crossing the robot's way, timed to meet it.
Status Fast(const Model& m, double density, uint64_t seed, Scenario* s) {
  const auto& cfg = m.cfg.scenario().suite();
  Rng rng(MixSeed(seed, 0xfa57ULL));
  Frame f;
  NAVSAFE_RETURN_IF_ERROR(PlaceFrame(m, cfg.path_length_m(), &rng, s, &f));
  Placed placed;
  AddRandomWalkers(m, Scaled(cfg.fast_walkers(), density), 0, &rng, &placed, s);
  for (HumanSpec& h : s->humans) {
    h.desired_speed_mps = rng.Uniform(cfg.fast_speed_min_mps(), cfg.fast_speed_max_mps());
  }
  CrossPaths(m, CrossParams{1.0, 0.2, 0.8, 0.5, false}, seed, s);
  s->name = "fast";
  return Status::Ok();
}

// dense: the §8 set, every walker's route made to meet the robot's way.
Status Dense(const Model& m, const std::shared_ptr<const StaticWorld>& base_world,
             const BenchmarkSet& set, uint64_t seed, Scenario* s) {
  const auto& cfg = m.cfg.scenario().suite();
  NAVSAFE_RETURN_IF_ERROR(
      GenerateImpl(m, base_world, set.num_humans, set.classes_round_robin, 0.0, seed, s));
  CrossPaths(
      m,
      CrossParams{cfg.dense_meet_fraction(), cfg.dense_along_min(), cfg.dense_along_max(),
                  cfg.dense_lateral_m(), true, cfg.dense_min_approach_m(), cfg.dense_speed_factor(),
                  cfg.dense_beyond_min_m(), cfg.dense_beyond_max_m()},
      seed, s);
  s->name = "dense" + std::to_string(set.num_humans);
  return Status::Ok();
}

}  // namespace

Status GenerateSuiteScenario(const Model& m, const std::shared_ptr<const StaticWorld>& base_world,
                             const BenchmarkSet& set_in, uint64_t seed, Scenario* out) {
  if (!base_world) return Status::InvalidArgument("suite scenario: no world");
  if (!(set_in.density > 0.0) || !std::isfinite(set_in.density)) {
    return Status::InvalidArgument("suite scenario: density must be finite and > 0");
  }
  BenchmarkSet set = set_in;
  if (set.family == SetFamily::kCrowd) {
    // An even mix of the six families, one per episode.
    static constexpr SetFamily kMix[] = {SetFamily::kCircle,   SetFamily::kFlows,
                                         SetFamily::kStanding, SetFamily::kCorridor,
                                         SetFamily::kClutter,  SetFamily::kFast};
    set = SuiteBenchmarkSet(kMix[Rng(MixSeed(seed, 0xc20dULL)).UniformInt(6)]);
    set.density = set_in.density;
  }
  Scenario s;
  s.world = base_world;
  Status st;
  switch (set.family) {
    case SetFamily::kDense:
      if (set.density != 1.0) set.num_humans = Scaled(set.num_humans, set.density);
      st = Dense(m, base_world, set, seed, &s);
      break;
    case SetFamily::kCircle:
      st = CircleCrossing(m, set.num_humans < 0 ? 10 : Scaled(set.num_humans, set.density), seed,
                          &s);
      break;
    case SetFamily::kFlows:
      st = Flows(m, set.density, seed, &s);
      break;
    case SetFamily::kStanding:
      st = Standing(m, set.density, seed, &s);
      break;
    case SetFamily::kCorridor:
      st = Corridor(m, set.density, seed, &s);
      break;
    case SetFamily::kClutter:
      st = Clutter(m, set.density, seed, &s);
      break;
    case SetFamily::kFast:
      st = Fast(m, set.density, seed, &s);
      break;
    default:
      return Status::InvalidArgument("suite scenario: not a suite family");
  }
  NAVSAFE_RETURN_IF_ERROR(st);
  *out = std::move(s);
  return Status::Ok();
}

}  // namespace internal
}  // namespace navsafe
