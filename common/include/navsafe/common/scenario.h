// Scenarios: the fixed part of one episode (start, goal, humans and their
// waypoints, static geometry). Generated from a seed (random episodes, the
// benchmark set) or loaded from JSON/text files (configs/scenarios/).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "navsafe/common/model.h"
#include "navsafe/common/static_world.h"
#include "navsafe/common/status.h"
#include "navsafe/common/types.h"

namespace navsafe {

class Rng;

struct HumanSpec {
  int32_t class_index = 0;
  Vec2 start;
  std::vector<Vec2> waypoints;
  WaypointMode mode = WaypointMode::kLoop;
  // Desired speed [m/s]; < 0 = the class's (with the config's jitter).
  double desired_speed_mps = -1.0;
};

// Immutable once built; shared between the env and observers (thread-safe
// const access).
struct Scenario {
  std::string name;
  Vec2 robot_start;
  double robot_heading_rad = 0.0;
  Vec2 goal;
  std::vector<HumanSpec> humans;
  int32_t max_steps = 0;  // 0 = the config's
  std::shared_ptr<const StaticWorld> world;
};

// Seed streams: training and evaluation seeds come from disjoint sets (the top
// bit tells them apart), so an evaluation episode is never trained on.
enum class SeedStream : uint64_t { kTraining = 0, kEvaluation = 1 };
uint64_t EpisodeSeed(SeedStream stream, uint64_t base_seed, uint64_t index);
SeedStream StreamOfSeed(uint64_t seed);

// The empty arena / config map world, built once and shared.
Status BuildConfigWorld(const Model& m, std::shared_ptr<const StaticWorld>* out);

// A random episode: `num_humans` humans (or a count drawn per seed in
// [scenario.num_humans_min, num_humans] when that is set; class round-robin or uniform per
// config), random waypoints, start–goal ≥ min distance, spawn clearance,
// random static obstacles when configured (then a fresh world; otherwise
// `base_world` is shared). Deterministic in the seed.
Status GenerateRandomScenario(const Model& m, const std::shared_ptr<const StaticWorld>& base_world,
                              int num_humans, uint64_t seed, Scenario* out);

// The generator behind a named set: SPEC §8's random episodes (paper, hard,
// crossing), the dense set, or one of the crowd suite's families
// (docs/scenarios.md, "The crowd suite").
enum class SetFamily : int32_t {
  kRandom = 0,    // random routes (GenerateRandomScenario's, benchmark form)
  kDense = 1,     // the §8 set, the walkers' routes made to meet the robot's way
  kCircle = 2,    // CrowdNav's circle crossing
  kFlows = 3,     // groups walking head-on and overtaking
  kStanding = 4,  // individuals, pairs and groups standing on and beside the path
  kCorridor = 5,  // a corridor or doorway with walkers and standing people
  kClutter = 6,   // random static obstacles near the path, with walkers
  kFast = 7,      // fast walkers crossing the robot's way
  kCrowd = 8,     // each episode one of circle..fast, drawn from its seed
};

// A named evaluation set. `hard` = 15 humans, classes uniform.
struct BenchmarkSet {
  int num_humans = 7;
  bool classes_round_robin = true;
  // Share of the walkers sent across the robot's way first (as the
  // training option scenario.crossing_fraction; 0 for SPEC's sets).
  double crossing_fraction = 0.0;
  // Which of the sets below (ServerStatus.benchmark_set): 0 paper, 1 hard,
  // 2 crossing, 3 dense, 4 circle, 5 flows, 6 standing, 7 corridor,
  // 8 clutter, 9 fast, 10 crowd.
  int32_t id = 0;
  SetFamily family = SetFamily::kRandom;
  // Scales a suite family's default density (people, groups, obstacles):
  // 1 for the evaluation sets; training draws it (scenario.suite_density_*).
  double density = 1.0;
};
BenchmarkSet PaperBenchmarkSet();
BenchmarkSet HardBenchmarkSet();
// The paper's set with half of the walkers crossing the robot's way, timed
// to meet it (docs/evaluation.md, "Crossing walkers"): the same seeds,
// robots and people as PaperBenchmarkSet, the crossers' first leg aside.
BenchmarkSet CrossingBenchmarkSet();
// The paper's density (docs/scenarios.md, "dense"): the §8 set with every
// walker's route made to meet the robot's way (scenario.suite.dense_*).
BenchmarkSet DenseBenchmarkSet();
// A crowd-suite family at its default density (kCircle .. kCrowd); the
// circle's crowd is scenario.suite.circle_humans unless num_humans is set.
BenchmarkSet SuiteBenchmarkSet(SetFamily family);
// The set a command line names ("paper", "hard", "crossing", "dense",
// "circle", "flows", "standing", "corridor", "clutter", "fast", "crowd");
// false for any other name.
bool BenchmarkSetByName(const std::string& name, BenchmarkSet* out);
// The name of the set with this id, or "unknown".
const char* BenchmarkSetName(int32_t id);
// Every name BenchmarkSetByName takes, "a|b|c" (for usage lines).
std::string BenchmarkSetNames();
// Whether the set is one of the crowd suite's (its straight-to-goal floor
// is printed beside its results).
bool IsSuiteSet(const BenchmarkSet& set);
// The set's label in reports: "benchmark-7", "hard-15", "crossing-7",
// "dense-7", "circle-10" (their human count, which --humans may change);
// "flows", "standing", ... for the other families.
std::string BenchmarkSetLabel(const BenchmarkSet& set);
Status GenerateBenchmarkScenario(const Model& m,
                                 const std::shared_ptr<const StaticWorld>& base_world,
                                 const BenchmarkSet& set, uint64_t seed, Scenario* out);

// The semantic-margin (encounter) set, docs/evaluation.md: one human of
// class `class_index` standing on the robot's straight path to its goal
// (config scenario.encounter_*). The geometry comes from `seed` alone, so the
// episodes of one seed with different classes are paired: only the class
// differs. The class-shuffle ablation on this set shows whether distance
// margins come from the semantics.
Status GenerateEncounterScenario(const Model& m,
                                 const std::shared_ptr<const StaticWorld>& base_world,
                                 int class_index, uint64_t seed, Scenario* out);
// The gap form: two people of `classes` (left, right) stand side by side
// across the path, encounter_gap_{min,max}_m apart, the gap centred on it.
// One class = the form above, three = the trio form below. The geometry
// comes from `seed` alone.
Status GenerateEncounterScenario(const Model& m,
                                 const std::shared_ptr<const StaticWorld>& base_world,
                                 const std::vector<int>& classes, uint64_t seed, Scenario* out);

// The trio form (three classes): an adult, a child and an elder standing
// around the path at 30 %, 50 % and 70 % of it, alternately to either side
// (scenario.suite.trio_lateral_max_m); classes[i] stands at position i, so
// the rotations of one seed differ in the labels alone.

// Loads a scenario file (.json or text-format). Errors name the file, the
// field and the bad value (unknown class, NaN coordinate, missing field).
Status LoadScenarioFile(const Model& m, const std::string& path, Scenario* out);

}  // namespace navsafe
